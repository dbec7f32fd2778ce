"""Findings of MODEL.md that our model does not reproduce, in one place.

Each key is a finding id used by tests/python/test_paper.py (run ``pytest tests/python -q
--collect-only -k finding`` for the list; ids look like ``T1-Pu-grows-D`` or ``T1-Pl>Pu-D2``). Each
value states the measured disagreement, e.g. ``"level 0: Pu(D3)=2.1 < Pu(D2)=2.4 mm"``.

A listed finding's test is marked ``xfail(strict=True)``: its assertion is unchanged, the
disagreement shows in every run, and the test turns into a failure (XPASS strict) as soon as the
model improves and the finding holds, so the entry must then be removed. Never loosen an assertion
instead of listing it here.
"""

KNOWN_DISAGREEMENTS: dict[str, str] = {
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=7.11, A(M2)=49.36, A(M3)=41.50, A(M4)=55.11',
    'T1-S-closed-ring-2': 'level 1: S2: W=20.66, H=3.01, A=46.72',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=-0.41, Pu(S2)=0.23, Pu(S3)=0.93, Pu(S4)=1.88',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=29.43 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=36.09 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U3L2': 'level 1: Pl(U3L2)=5.103, Pu(U3L2)=5.181',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=4.20, Pu(U4L2)=6.43',
    'T2-Pl>Pu-U4L3': 'level 1: Pl(U4L3)=6.002, Pu(U4L3)=6.159',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=5.10, Pl(U3L3)=6.96; A(U3L2)=22.71, A(U3L3)=16.31',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=4.20, Pl(U4L3)=6.00; A(U4L2)=30.69, A(U4L3)=22.85',
}
