"""The README's validation table (mlg_solver.analysis.validation.rows) against the paper's values,
which are written here, beside the tolerance each comparison is held to, not taken from the code under
test. The computed column is the code's (dense closed-form scans of the model)."""

import re

import pytest

from mlg_solver.analysis.validation import rows

# (words of the row's statement, unlock mode, paper value, unit, tolerance, where in the paper)
PAPER = [
    ("peak F_act, b = 10% L1, psi_d = 6 deg", "F_unlock = 0", 230.0, "kN", 15.0, "Fig. 8a"),
    ("peak F_act, b = 10% L1, psi_d = 6 deg", "F_unlock held", 230.0, "kN", 15.0, "Fig. 8a"),
    ("efficiency, b = 10% L1, psi_d = 6 deg", "F_unlock = 0", 92.0, "%", 3.0, "Fig. 10a"),
    ("efficiency, b = 10% L1, psi_d = 6 deg", "F_unlock held", 92.0, "%", 3.0, "Fig. 10a"),
    ("efficiency, b = 10% L1, psi_d = 50 deg", "F_unlock = 0", 43.0, "%", 3.0, "Fig. 10b"),
    ("efficiency, b = 10% L1, psi_d = 50 deg", "F_unlock held", 43.0, "%", 3.0, "Fig. 10b"),
    ("peak F_act, b = 35% L1, psi_d = 6 deg", "F_unlock = 0", 140.0, "kN", 10.0, "Fig. 13c"),
    ("peak F_act, b = 35% L1, psi_d = 6 deg", "F_unlock held", 140.0, "kN", 10.0, "Fig. 13c"),
    # the text says 40 kN, Fig. 13c reads 40-45 kN: the middle, +-5 kN covers both
    ("minimum over psi_d of the peak F_act, b = 35% L1", "F_unlock = 0", 42.5, "kN", 5.0, "Sec. 3.5, Fig. 13c"),
]
# rows where the model differs from the paper for a reason docs/model.md explains (paper's value as printed)
EXPLAINED = {
    "psi_d of the minimum retracted actuator length": "30 deg",  # Sec. 3.3: atan(0.5) is 26.57 deg
    "minimum over psi_d of the peak F_act, b = 10% L1": "180 kN at 27 deg",  # Sec. 3.5
}


@pytest.fixture(scope="module")
def table():
    return rows()


def _value(text, unit):
    m = re.fullmatch(r"(-?[0-9.]+) " + re.escape(unit), text)
    assert m, (text, unit)
    return float(m.group(1))


def _row(table, words, mode):
    found = [r for r in table if r.statement.startswith(words) and r.mode.startswith(mode)]
    assert len(found) == 1, (words, mode, [r.statement for r in found])
    return found[0]


@pytest.mark.parametrize("words, mode, paper, unit, tol, where", PAPER, ids=[f"{p[5]}:{p[1]}" for p in PAPER])
def test_computed_value_is_within_the_tolerance_of_the_paper(table, words, mode, paper, unit, tol, where):
    r = _row(table, words, mode)
    assert _value(r.paper, unit) == paper, f"the code's table quotes {r.paper} for {where}"
    assert abs(_value(r.computed, unit) - paper) <= tol, (r.statement, r.computed, f"paper {paper} {unit} +-{tol}")
    assert r.ok and r.agrees_with_paper


def test_every_validation_row_holds(table):
    assert len(table) >= 12
    failed = [(r.statement, r.paper, r.computed, r.tolerance) for r in table if not r.ok]
    assert not failed


def test_known_differences_are_marked(table):
    diffs = {next(k for k in EXPLAINED if r.statement.startswith(k)): r.paper
             for r in table if not r.agrees_with_paper}  # fmt: skip
    assert diffs == EXPLAINED
