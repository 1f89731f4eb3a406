"""The paper's statements that the model alone can check (docs/validation.md), computed.

Each row: the statement, what the paper reports (read from its text or its figures by eye), the
computed value, the tolerance we hold the comparison to, whether it holds, the unlock mode used,
and the command that reproduces it. ``tests/analysis/test_validation.py`` asserts every row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mlg_solver.gears.geometric import min_retracted_length_psi_d
from mlg_solver.analysis.metrics import scan
from mlg_solver.gears.params import GearParams


@dataclass(frozen=True)
class Row:
    statement: str
    paper: str
    computed: str
    tolerance: str
    ok: bool
    mode: str
    command: str
    note: str = ""
    agrees_with_paper: bool = True  # False: the check is against an explained expectation instead


def min_peak_over_psi(b, psi_lo=2.0, psi_hi=60.0, step=0.01, theta_start=89.5, n_theta=1801):
    """(psi_d [deg], peak force [N]) minimising the peak F_act over psi_d, F_unlock = 0.

    Dense grid in (Theta1, psi_d) through the vectorised closed form, then the grid minimum.
    """
    import numpy as np

    from mlg_solver.gears.statics import equilibrium_batch

    p = GearParams().with_actuator(b=b)
    th = np.radians(np.linspace(theta_start, 0.0, n_theta))[:, None]
    psi = np.radians(np.arange(psi_lo, psi_hi + step / 2, step))[None, :]
    F = equilibrium_batch(p, th, psi_d=psi, check=False).actuator_force
    peak = F.max(axis=0)
    i = int(np.argmin(peak))
    return math.degrees(psi[0, i]), float(peak[i])


def _metrics(b_frac=0.10, psi=6.0, unlock="fixed"):
    p = GearParams()
    p = p.with_actuator(b=b_frac * p.L1, psi_d=math.radians(psi))
    return scan(p, unlock=unlock)


def _num(statement, paper, value, unit, tol, mode, command, note=""):
    return Row(statement, f"{paper:g} {unit}", f"{value:.1f} {unit}", f"+-{tol:g} {unit}",
               abs(value - paper) <= tol, mode, command, note)  # fmt: skip


def rows() -> list[Row]:
    out = []
    L1 = GearParams().L1
    b35 = f"{0.35 * L1:.4g}"
    for unlock in ("fixed", "start"):
        flag = "" if unlock == "fixed" else " --unlock-from-start"
        mode = "F_unlock = 0" if unlock == "fixed" else "F_unlock held at start-point value"
        *_, m6 = _metrics(0.10, 6, unlock)
        *_, m50 = _metrics(0.10, 50, unlock)
        *_, m35 = _metrics(0.35, 6, unlock)
        *_, m35_38 = _metrics(0.35, 38, unlock)
        out += [
            _num("peak F_act, b = 10% L1, psi_d = 6 deg (interior maximum, Fig. 8a)", 230, m6.peak_force / 1e3,
                 "kN", 15, mode, f"mlg scan --psi-d 6{flag}",
                 f"{m6.peak_kind} at Theta1 = {math.degrees(m6.peak_theta1):.1f} deg"),
            _num("efficiency, b = 10% L1, psi_d = 6 deg (Fig. 10a)", 92, 100 * m6.efficiency, "%", 3, mode,
                 f"mlg scan --psi-d 6{flag}"),
            _num("efficiency, b = 10% L1, psi_d = 50 deg (Fig. 10b)", 43, 100 * m50.efficiency, "%", 3, mode,
                 f"mlg scan --psi-d 50{flag}"),
            Row("psi_d = 50 deg: no interior maximum; the peak is the retracted hold, 'slightly higher' than "
                "the 6 deg maximum (Fig. 8b)", "hold > 6 deg peak, no maximum",
                f"{m50.peak_kind}, {m50.peak_force / 1e3:.1f} kN = {m50.peak_force / m6.peak_force:.3f} x",
                "kind matches, ratio in (1, 1.25)",
                m50.peak_kind == "retracted_hold" and 1.0 < m50.peak_force / m6.peak_force < 1.25,
                mode, f"mlg scan --psi-d 50{flag}"),
            _num("peak F_act, b = 35% L1, psi_d = 6 deg (Fig. 13c)", 140, m35.peak_force / 1e3, "kN", 10, mode,
                 f"mlg scan --b {b35} --psi-d 6{flag}", m35.peak_kind),
        ]  # fmt: skip
        if unlock == "fixed":
            psi35, f35 = min_peak_over_psi(0.35 * L1)
            out.append(
                _num("minimum over psi_d of the peak F_act, b = 35% L1 (Fig. 13c: 40 kN at 38 deg)", 42.5, f35 / 1e3,
                     "kN", 5, mode, f"mlg scan --b {b35} --psi-d {psi35:.2f}",
                     f"at psi_d = {psi35:.2f} deg (paper 38); paper text 40 kN, Fig. 13c 40-45 kN")  # fmt: skip
            )
        out += [
        ]  # fmt: skip
    psi_min = math.degrees(min_retracted_length_psi_d(0.29, 0.29))
    psi10, f10 = min_peak_over_psi(0.10 * L1)
    out += [
        Row("psi_d of the minimum retracted actuator length, a = b = 10% L1 (Sec. 3.3)", "30 deg",
            f"{psi_min:.2f} deg", "docs/model.md (Departures): atan(b/(a+b)) = 26.57 deg, +-0.01",
            abs(psi_min - 26.565) < 0.01,
            "geometry", "mlg solve --theta1 0 --psi-d 26.565 --json",
            "paper: 'tan psi_d = 0.5, i.e. 30 deg' is an arithmetic slip: atan(0.5) = 26.57 deg", False),
        Row("minimum over psi_d of the peak F_act, b = 10% L1 (Sec. 3.5)", "180 kN at 27 deg",
            f"{f10 / 1e3:.1f} kN at {psi10:.2f} deg",
            "docs/model.md (Departures): about 156 kN at 26.57 deg (+-2 kN, +-0.5 deg)",
            abs(f10 / 1e3 - 156) < 2 and abs(psi10 - 26.565) < 0.5, "F_unlock = 0",
            f"mlg scan --psi-d {psi10:.2f}",
            "conservative model: the hold force at Theta1 = 0 is proportional to L_act(0), smallest at 26.57 deg; "
            "Table 1's masses give 156 kN there; the paper's 180 kN implies a larger gravity moment than its "
            "masses allow", False),
    ]  # fmt: skip
    return out


def table_markdown(rs: list[Row] | None = None) -> str:
    rs = rows() if rs is None else rs
    lines = [
        "| statement | paper | computed | check | holds | unlock mode | reproduce | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rs:
        lines.append(
            f"| {r.statement} | {r.paper} | {r.computed} | {r.tolerance} | "
            f"{('yes' if r.agrees_with_paper else 'yes; differs from paper, explained') if r.ok else 'NO'} | {r.mode} "
            f"| `{r.command}` | {r.note} |"
        )
    return "\n".join(lines)
