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
    'T1-A-grows-D': 'level 1: A(D1)=81.424, A(D2)=81.276, A(D3)=58.258, A(D4)=58.269',
    'T1-H-grows-D': 'level 1: H(D1)=3.362, H(D2)=3.862, H(D3)=3.094, H(D4)=2.912',
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=67.337, A(M2)=72.496, A(M3)=48.124, A(M4)=42.171',
    'T1-Pl>Pu-S1': 'level 1: Pl(S1)=0.465, Pu(S1)=0.764',
    'T1-Pl>Pu-S2': 'level 1: Pl(S2)=0.524, Pu(S2)=0.650',
    'T1-Pu-grows-D': 'level 1: Pu(D1)=0.554, Pu(D2)=0.290, Pu(D3)=0.909, Pu(D4)=1.441',
    'T1-Pu-grows-M': 'level 1: Pu(M1)=0.651, Pu(M2)=0.474, Pu(M3)=0.872, Pu(M4)=1.490',
    'T1-S-closed-ring-1': "level 1: S1: {'W': 28.1, 'H': 2.739995296020366, 'A': 63.55699245081514}",
    'T1-S-closed-ring-2': "level 1: S2: {'W': 27.38, 'H': 3.582126952206981, 'A': 71.42764494425035}",
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=0.764, Pu(S2)=0.650, Pu(S3)=0.703, Pu(S4)=1.088',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=46.682 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=37.066 mm², expected a small opening 0 < A < 5',
    'T1-W-grows-D': 'level 1: W(D1)=30.380, W(D2)=28.140, W(D3)=28.060, W(D4)=29.440',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=3.172, Pu(U4L2)=4.873',
    'T2-Pl>Pu-U4L3': 'level 1: Pl(U4L3)=4.244, Pu(U4L3)=4.432',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=3.859, Pl(U3L3)=4.731; A(U3L2)=28.57, A(U3L3)=12.64',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=3.172, Pl(U4L3)=4.244; A(U4L2)=19.234, A(U4L3)=0.000',
}
