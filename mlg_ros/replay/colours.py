"""Colours of the replay: links and stays, family members (viridis in parameter order), folds
(maxima red, minima blue, as the paper's Figs. 8, 10, 12), the bags replayed together."""

from __future__ import annotations

import numpy as np

from mlg_ros.bags.reader import Recording

C_STRUT = (150, 170, 205)
C_LINK2, C_LINK3 = (245, 160, 40), (210, 120, 20)  # sidestay
C_LINK4, C_LINK5 = (80, 200, 110), (40, 150, 80)  # lockstay
C_ACTUATOR = (200, 90, 230)  # single branch: actuator and its force curves
C_JOINT = (240, 240, 240)
C_WHEEL = (90, 90, 100)
C_NORMAL = (0, 200, 220)
C_TRACE = (230, 70, 70)  # joint traces (red, as the paper's Fig. 3)
# Every stay's colours: (link 2, link 3, link 4, link 5, traces of its moving joints). Stay 1 keeps
# the colours above (sidestay orange, lockstay green, red traces); stay 2 a second pair of hues
# (sidestay blue, lockstay magenta, yellow traces); stays 3.. teal / violet, then the list repeats.
STAY_COLOURS = (
    (C_LINK2, C_LINK3, C_LINK4, C_LINK5, C_TRACE),
    ((80, 150, 255), (40, 100, 210), (240, 90, 200), (180, 50, 150), (250, 220, 60)),
    ((60, 220, 200), (30, 160, 150), (170, 120, 255), (120, 80, 210), (255, 150, 200)),
)
# Lone branches of the 2nd, 3rd, .. bag replayed together (the first keeps C_ACTUATOR)
BAG_COLOURS = ((200, 90, 230), (255, 170, 40), (60, 200, 255), (140, 230, 90), (255, 110, 110))
C_FOLD_MAX = (255, 40, 40)  # maxima and their locus
C_FOLD_MIN = (70, 140, 255)
C_AXES = (170, 170, 170)
C_GRID = (60, 60, 64)
C_RECT = (255, 210, 80)
C_TEXT = (225, 225, 225)
# Family members: viridis anchors, interpolated; its darkest purple (68, 1, 84) is lightened to
# (130, 80, 190) so that the first member's curve and label read on the viewer's dark background.
_VIRIDIS = np.array([(130, 80, 190), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)], float)


def family_colour(i: int, n: int) -> tuple:
    if n <= 1:
        return C_ACTUATOR
    x = i / (n - 1) * (len(_VIRIDIS) - 1)
    k = min(int(x), len(_VIRIDIS) - 2)
    c = _VIRIDIS[k] + (x - k) * (_VIRIDIS[k + 1] - _VIRIDIS[k])
    return tuple(int(round(v)) for v in c)


def stay_colours(k: int) -> tuple:
    """(link 2, link 3, link 4, link 5, knee traces) colours of stay ``k`` (0-based)."""
    return STAY_COLOURS[k % len(STAY_COLOURS)]


def fold_colour(kind_is_maximum: bool) -> tuple:
    return C_FOLD_MAX if kind_is_maximum else C_FOLD_MIN


def assign_colours(r: Recording) -> Recording:
    """One colour per branch: family members in viridis order of their parameter, fold curves red
    (maxima) or blue (minima), a lone branch the actuator colour."""
    members = sorted((b for b in r.branches if b.is_member), key=lambda b: (b.parameter_name, b.parameter_value))
    if len(members) > 1:
        for i, br in enumerate(members):
            br.colour = family_colour(i, len(members))
    kind = r.metadata.get("mlg_run", {}).get("fold_kind", "maximum")
    for br in r.branches:
        if br.is_fold_curve:
            br.colour = fold_colour(kind != "minimum")
    return r
