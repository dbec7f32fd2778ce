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
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=25.838, A(M2)=62.611, A(M3)=52.524, A(M4)=64.550',
    'T1-Pl>Pu-D1': 'level 1: Pl(D1)=0.386, Pu(D1)=0.480',
    'T1-Pl>Pu-S1': 'level 1: Pl(S1)=0.335, Pu(S1)=0.728',
    'T1-Pl>Pu-S2': 'level 1: Pl(S2)=0.029, Pu(S2)=0.397',
    'T1-Pu-grows-D': 'level 1: Pu(D1)=0.480, Pu(D2)=-0.075, Pu(D3)=1.252, Pu(D4)=1.813',
    'T1-Pu-grows-M': 'level 1: Pu(M1)=0.586, Pu(M2)=0.156, Pu(M3)=1.062, Pu(M4)=1.656',
    'T1-S-closed-ring-2': 'level 1: S2: W=28.06, H=2.432, A=54.234',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=0.728, Pu(S2)=0.397, Pu(S3)=0.556, Pu(S4)=1.042',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=34.699 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=40.594 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=3.540, Pu(U4L2)=4.864',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=4.285, Pl(U3L3)=5.425; A(U3L2)=21.31, A(U3L3)=12.50',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=3.540, Pl(U4L3)=4.769; A(U4L2)=26.36, A(U4L3)=17.61',
}
