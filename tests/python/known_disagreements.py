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
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=10.34, A(M2)=41.19, A(M3)=33.74, A(M4)=42.82',
    'T1-S-closed-ring-2': 'level 1: S2: W=17.94, H=3.02, A=40.41',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=-0.03, Pu(S2)=0.60, Pu(S3)=1.15, Pu(S4)=1.88',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=25.91 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=29.08 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U3L2': 'level 1: Pl(U3L2)=5.15, Pu(U3L2)=6.19',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=4.45, Pu(U4L2)=7.37',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=5.15, Pl(U3L3)=7.39; A(U3L2)=22.34, A(U3L3)=15.37',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=4.45, Pl(U4L3)=6.54; A(U4L2)=30.11, A(U4L3)=22.04',
}
