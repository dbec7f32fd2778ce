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
    'T1-M-area-rises-then-falls': 'level 1: A(M1)=8.53, A(M2)=41.17, A(M3)=34.38, A(M4)=43.37',
    'T1-S-closed-ring-2': 'level 1: S2: W=17.62, H=2.97, A=39.24',
    'T1-S-no-upper-protrusion': 'level 1: Pu(S1)=0.05, Pu(S2)=0.64, Pu(S3)=1.19, Pu(S4)=1.85',
    'T1-S-small-opening-ring-3': 'level 1: A(S3)=25.50 mm², expected a small opening 0 < A < 5',
    'T1-S-small-opening-ring-4': 'level 1: A(S4)=29.11 mm², expected a small opening 0 < A < 5',
    'T2-Pl>Pu-U3L2': 'level 1: Pl(U3L2)=5.203, Pu(U3L2)=5.933',
    'T2-Pl>Pu-U4L2': 'level 1: Pl(U4L2)=4.28, Pu(U4L2)=7.22',
    'T2-lower-outward-U3': 'level 1: Pl(U3L2)=5.20, Pl(U3L3)=7.30; A(U3L2)=21.12, A(U3L3)=16.27',
    'T2-lower-outward-U4': 'level 1: Pl(U4L2)=4.28, Pl(U4L3)=6.56; A(U4L2)=27.22, A(U4L3)=22.65',
}
