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
    'T1-A-grows-D': 'level 1: A(D1)=50.092, A(D2)=30.841, A(D3)=16.135, A(D4)=16.146',
    'T1-H-grows-D': 'level 1: H(D1)=1.765, H(D2)=1.381, H(D3)=0.898, H(D4)=0.810',
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=42.769, A(M2)=22.296, A(M3)=6.528, A(M4)=2.673',
    'T1-Pl>Pu-D1': 'level 1: Pl(D1)=0.574, Pu(D1)=0.673',
    'T1-Pl>Pu-S1': 'level 1: Pl(S1)=-0.087, Pu(S1)=0.860',
    'T1-Pu-grows-D': 'level 1: Pu(D1)=0.673, Pu(D2)=0.496, Pu(D3)=0.898, Pu(D4)=1.355',
    'T1-Pu-grows-M': 'level 1: Pu(M1)=0.769, Pu(M2)=0.451, Pu(M3)=0.773, Pu(M4)=1.333',
    'T1-S-closed-ring-1': "level 1: S1: {'W': 42.900000000000006, 'H': 0.6248382412856373, 'A': 24.208683584063944}",
    'T1-S-closed-ring-2': "level 1: S2: {'W': 34.940000000000005, 'H': 0.8207607154673829, 'A': 19.667731548819873}",
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=0.860, Pu(S2)=0.581, Pu(S3)=0.639, Pu(S4)=0.955',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=0.000 mm², expected a small opening 0 < A < 5',
    'T1-W-grows-D': 'level 1: W(D1)=36.060, W(D2)=38.620, W(D3)=38.260, W(D4)=43.820',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=2.471, Pu(U4L2)=4.384',
    'T2-U3L2-rounding-area': 'level 1: A(U3L2)=0.000 mm², rounding range 20-30',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=2.730, Pl(U3L3)=4.434; A(U3L2)=0.000, A(U3L3)=0.000',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=2.471, Pl(U4L3)=4.116; A(U4L2)=0.000, A(U4L3)=0.000',
}
