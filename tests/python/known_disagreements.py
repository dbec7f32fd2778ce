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
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=6.80, A(M2)=49.08, A(M3)=41.00, A(M4)=55.16',
    'T1-S-closed-ring-2': 'level 1: S2: W=20.58, H=3.00, A=46.33',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=-0.40, Pu(S2)=0.24, Pu(S3)=0.94, Pu(S4)=1.91',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=29.28 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=35.48 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U3L2': 'level 1: Pl(U3L2)=5.084, Pu(U3L2)=5.267',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=4.21, Pu(U4L2)=6.69',
    'T2-Pl>Pu-U4L3': 'level 1: Pl(U4L3)=5.997, Pu(U4L3)=6.243',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=5.08, Pl(U3L3)=7.01; A(U3L2)=22.59, A(U3L3)=16.03',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=4.21, Pl(U4L3)=6.00; A(U4L2)=31.83, A(U4L3)=23.14',
}
