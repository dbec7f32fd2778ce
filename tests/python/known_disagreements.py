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
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=20.947, A(M2)=62.973, A(M3)=56.643, A(M4)=71.221',
    'T1-Pl>Pu-S2': 'level 1: Pl(S2)=0.081, Pu(S2)=0.109',
    'T1-Pl>Pu-S3': 'level 1: Pl(S3)=0.719, Pu(S3)=0.904',
    'T1-Pl>Pu-S4': 'level 1: Pl(S4)=1.365, Pu(S4)=1.511',
    'T1-S-closed-ring-2': 'level 1: S2: W=28.10, H=2.500, A=55.784',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=-0.523, Pu(S2)=0.109, Pu(S3)=0.904, Pu(S4)=1.511',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=35.978 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=43.707 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=3.480, Pu(U4L2)=5.646',
    'T2-Pl>Pu-U4L3': 'level 1: Pl(U4L3)=4.644, Pu(U4L3)=5.326',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=4.219, Pl(U3L3)=5.342; A(U3L2)=27.57, A(U3L3)=19.51',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=3.480, Pl(U4L3)=4.644; A(U4L2)=39.15, A(U4L3)=30.61',
}
