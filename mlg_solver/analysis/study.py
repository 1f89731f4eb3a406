"""The paper's actuator-placement case study (its Sections 3.2-3.5), as one run.

For b = 10, 15, ..., 35 % of L1 (a = 10 % L1): the family of retraction branches over psi_d = 1..60
deg (1 deg steps), with each member's peak force (and its kind), efficiency, stroke, minimum and
maximum actuator length (Figs. 9, 11, 13) and its folds; the fold loci in (psi_d, F_act),
continued on the extended system of the full model from the folds at psi_d = 6 deg, with cusps and
where each locus leaves the retraction range (Figs. 8c, 10c, 12); and the locus of maxima in
(b, F_act) at psi_d = 6 deg. Writes its data (figures-as-data, JSON and CSV) to ``out_dir``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from mlg_solver.analysis.metrics import DEFAULT_START
from mlg_solver.gears.params import GearParams
from mlg_solver.analysis.retraction import Family, FoldCurve, fold_curve_run, rescale_samples, rescaled_members

B_FRACTIONS = (0.10, 0.15, 0.20, 0.25, 0.30, 0.35)


@dataclass
class StudyResult:
    params: GearParams
    unlock: str
    psi_d_deg: np.ndarray
    families: dict  # b fraction -> Family
    fold_curves: dict  # (b fraction, label) -> FoldCurve
    b_curve: FoldCurve | None
    elapsed_s: float
    out_dir: str | None
    files: list = field(default_factory=list)

    def per_b(self):
        """Summary per b: peak at 6 deg, minimum peak over psi_d, where the maxima disappear."""
        rows = []
        for frac, fam in self.families.items():
            peaks = np.array([m.metrics.peak_force for m in fam.members])
            psi = np.degrees([m.value for m in fam.members])
            k6 = int(np.argmin(np.abs(psi - 6)))
            k50 = int(np.argmin(np.abs(psi - 50)))
            kmin = int(np.argmin(peaks))
            disappear = None
            cusps = []
            for label in ("maximum_up", "maximum_last"):
                fc = self.fold_curves.get((frac, label))
                if fc is not None and fc.end.get("reason") == "left_retraction_range":
                    disappear = max(disappear or -1.0, fc.end.get("psi_d_deg"))
            for label in ("maximum_up", "maximum_down", "maximum_last"):
                fc = self.fold_curves.get((frac, label))
                if fc is not None:
                    cusps += [round(c["psi_d_deg"], 6) for c in fc.cusps]
            cusps = sorted(set(cusps))
            with_max = [float(p) for p, m in zip(psi, fam.members) if any(f.kind == "maximum" for f in m.folds)]
            rows.append({
                "b_fraction": frac, "b": frac * self.params.L1,
                "peak_force_psi6": float(peaks[k6]), "peak_kind_psi6": fam.members[k6].metrics.peak_kind,
                "efficiency_psi6": fam.members[k6].metrics.efficiency,
                "efficiency_psi50": fam.members[k50].metrics.efficiency,
                "stroke_psi6": fam.members[k6].metrics.stroke, "stroke_psi50": fam.members[k50].metrics.stroke,
                "min_peak_force": float(peaks[kmin]), "min_peak_psi_d_deg": float(psi[kmin]),
                "min_peak_kind": fam.members[kmin].metrics.peak_kind,
                "maxima_locus_leaves_at_theta0_psi_d_deg": disappear,
                "psi_d_intervals_with_interior_maximum_deg": _grid_intervals(psi, with_max),
                "cusps_psi_d_deg": sorted(cusps),
            })  # fmt: skip
        return rows

    def summary_dict(self):
        return {
            "unlock_mode": self.unlock, "a": self.params.actuator.a,
            "psi_d_deg": [float(x) for x in self.psi_d_deg], "per_b": self.per_b(),
            "b_curve_end": None if self.b_curve is None else self.b_curve.end,
            "elapsed_s": self.elapsed_s, "files": self.files,
        }  # fmt: skip

    def summary_text(self):
        lines = [
            f"Case study (a = {self.params.actuator.a:.3g} m, psi_d = {self.psi_d_deg[0]:g}..{self.psi_d_deg[-1]:g} deg, "
            f"unlock mode {self.unlock}), {self.elapsed_s:.1f} s",
            f"{'b/L1':>5} {'peak@6 [kN]':>11} {'kind@6':>15} {'eff@6':>6} {'eff@50':>6} {'stroke@6':>8} "
            f"{'min peak [kN]':>13} {'at psi_d':>8} {'maxima leave at':>15} {'cusps [deg]':>12}",
        ]
        for r in self.per_b():
            leave = r["maxima_locus_leaves_at_theta0_psi_d_deg"]
            lines.append(
                f"{100 * r['b_fraction']:4.0f}% {r['peak_force_psi6'] / 1e3:11.1f} {r['peak_kind_psi6']:>15} "
                f"{100 * r['efficiency_psi6']:5.1f}% {100 * r['efficiency_psi50']:5.1f}% {r['stroke_psi6']:8.4f} "
                f"{r['min_peak_force'] / 1e3:13.1f} {r['min_peak_psi_d_deg']:8.1f} "
                f"{'-' if leave is None else f'{leave:.2f} deg':>15} "
                f"{', '.join(f'{c:.2f}' for c in r['cusps_psi_d_deg']) or '-':>12}"
            )
        if self.b_curve is not None and len(self.b_curve.b):
            e = self.b_curve.end
            lines.append(
                f"maxima locus in (b, F_act) at psi_d = 6 deg: {len(self.b_curve.b)} points, end: {e.get('message')}"
                + (f" at b = {e['b']:.4f} m ({100 * e['b'] / self.params.L1:.1f}% L1)" if e.get("b") else "")
            )
        if self.out_dir:
            lines.append(f"data written to {self.out_dir}/ ({len(self.files)} files)")
        return "\n".join(lines)


def _grid_intervals(grid, members):
    """Maximal runs of consecutive grid values that are in ``members``: [[lo, hi], ...]."""
    chosen = set(round(float(x), 9) for x in members)
    out, cur = [], None
    for x in grid:
        if round(float(x), 9) in chosen:
            cur = [float(x), float(x)] if cur is None else [cur[0], float(x)]
        elif cur is not None:
            out.append(cur)
            cur = None
    if cur is not None:
        out.append(cur)
    return out


def _family_rows(m, templates):
    """A member's rows of the family CSV, as csv.writer writes them (no number needs quoting), by
    one %-format over all of them; ``templates`` (by id of the angle array) keeps the formatted
    Theta1 column, which the members of a family share."""
    key = id(m.theta1)
    if key not in templates:
        t = np.degrees(m.theta1).tolist()
        templates[key] = (m.theta1, "".join(["%s,"] + [f"{x:.8g},%.8g,%.8g\r\n%s," for x in t[:-1]]
                                            + [f"{t[-1]:.8g},%.8g,%.8g\r\n"]) if t else "")  # fmt: skip
    tmpl = templates[key][1]
    n = len(m.theta1)
    vals = [f"{math.degrees(m.value):.6g}"] * (3 * n)
    vals[1::3], vals[2::3] = np.asarray(m.actuator_force, float).tolist(), np.asarray(m.actuator_length, float).tolist()
    return tmpl % tuple(vals)


def _write(out_dir, res: StudyResult):
    os.makedirs(out_dir, exist_ok=True)
    files = []
    templates = {}
    for frac, fam in res.families.items():
        path = os.path.join(out_dir, f"family_psi_d_b{round(100 * frac)}.csv")
        with open(path, "w", newline="") as fh:
            csv.writer(fh).writerow(["psi_d_deg", "theta1_deg", "actuator_force_N", "actuator_length_m"])
            fh.write("".join(_family_rows(m, templates) for m in fam.members))
        files.append(path)
        path = os.path.join(out_dir, f"metrics_b{round(100 * frac)}.csv")
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["psi_d_deg", "peak_force_N", "peak_kind", "peak_theta1_deg", "efficiency", "stroke_m",
                        "work_J", "min_length_m", "max_length_m", "folds"])  # fmt: skip
            for m in fam.members:
                mt = m.metrics
                folds = ";".join(f"{f.kind}@{math.degrees(f.theta1):.6f}deg={f.actuator_force:.6f}N" for f in m.folds)
                w.writerow([f"{math.degrees(m.value):.6g}", f"{mt.peak_force:.8g}", mt.peak_kind,
                            f"{math.degrees(mt.peak_theta1):.6g}", f"{mt.efficiency:.6g}", f"{mt.stroke:.8g}",
                            f"{mt.work:.8g}", f"{mt.min_length:.8g}", f"{mt.max_length:.8g}", folds])  # fmt: skip
        files.append(path)
    curves = {}
    for (frac, label), fc in list(res.fold_curves.items()) + ([(("b", "maximum"), res.b_curve)] if res.b_curve else []):
        curves[f"{frac}:{label}"] = {
            "vary": fc.vary, "psi_d_deg": np.degrees(fc.psi_d).tolist(), "b": fc.b.tolist(),
            "theta1_deg": np.degrees(fc.theta1).tolist(), "actuator_force": fc.actuator_force.tolist(),
            "kind": fc.kind, "cusps": fc.cusps, "end": fc.end,
        }  # fmt: skip
    path = os.path.join(out_dir, "fold_curves.json")
    with open(path, "w") as fh:
        json.dump(curves, fh)
    files.append(path)
    path = os.path.join(out_dir, "summary.json")
    res.files = files + [path]
    with open(path, "w") as fh:
        json.dump(res.summary_dict(), fh, indent=1)
    return res.files


def run_study(params: GearParams | None = None, out_dir: str | None = "out/study", unlock="fixed",
              quick=False, b_fractions=B_FRACTIONS, should_stop=None, on_progress=None) -> StudyResult:  # fmt: skip
    """Run the case study; ``quick`` uses psi_d in 5 deg steps (tests)."""
    params = params or GearParams()
    t0 = time.perf_counter()
    L1 = params.L1
    base = params.with_actuator(a=0.10 * L1)
    psi = np.arange(1.0, 61.0, 5.0 if quick else 1.0)
    if quick:
        psi = np.unique(np.r_[psi, 6.0, 50.0])
    fams: dict[float, Family] = {}
    curves: dict = {}
    # The sidestay's states and internal forces do not depend on the actuator: one continuation
    # branch (plus a grid) serves every design; each design rescales F_act = M_req / (b sin psi).
    smp = rescale_samples(base.with_actuator(psi_d=math.radians(6.0)), DEFAULT_START, 0.0, unlock)
    # every member of every family at once (one batch of fold locations, one work integral)
    t_f = time.perf_counter()
    fu = smp.base.unlock_force
    psi_r = np.radians(psi)
    p_run = base.replace(unlock_force=fu)
    designs = [pb.with_actuator(psi_d=float(v)) for pb in (p_run.with_actuator(b=frac * L1) for frac in b_fractions)
               for v in psi_r]  # fmt: skip
    everyone = rescaled_members(designs, list(psi_r) * len(b_fractions), smp)
    t_f = (time.perf_counter() - t_f) / max(len(b_fractions), 1)
    for n_b, frac in enumerate(b_fractions):
        if should_stop is not None and should_stop():
            break
        pb = base.with_actuator(b=frac * L1, psi_d=math.radians(6.0))
        members = everyone[n_b * len(psi) : (n_b + 1) * len(psi)]
        fams[frac] = Family("psi_d", members, smp.base, "rescale", t_f)
        if on_progress:
            on_progress(f"family b = {100 * frac:.0f}% L1")
        m6 = members[int(np.argmin(np.abs(psi - 6.0)))]
        for label, lo, hi, kind in (("maximum_up", 6.0, 60.0, "maximum"), ("maximum_down", 6.0, 1.0, "maximum"),
                                    ("minimum_up", 6.0, 60.0, "minimum")):  # fmt: skip
            f6 = next((f for f in m6.folds if f.kind == kind), None)
            if f6 is None:
                continue
            fc = fold_curve_run(pb, "psi_d", math.radians(lo), math.radians(hi), kind, unlock=smp.base.unlock_force,
                                ds_max=0.1, should_stop=should_stop, samples=smp, start_fold=f6)  # fmt: skip
            if len(fc.theta1):
                curves[(frac, label)] = fc
            if on_progress:
                on_progress(f"fold curve {label} b = {100 * frac:.0f}% L1")
        # maxima on a locus not connected to psi_d = 6 deg: follow the last one on the grid upwards
        with_max = [k for k, m in enumerate(members) if any(f.kind == "maximum" for f in m.folds)]
        up = curves.get((frac, "maximum_up"))
        reach = max(up.psi_d) if up is not None and len(up.psi_d) else -1.0
        if with_max and members[with_max[-1]].value > reach + 1e-9 and psi[with_max[-1]] < psi[-1]:
            m_last = members[with_max[-1]]
            f_last = next(f for f in m_last.folds if f.kind == "maximum")
            fc = fold_curve_run(pb, "psi_d", m_last.value, math.radians(psi[-1]), "maximum",
                                unlock=smp.base.unlock_force, ds_max=0.1, should_stop=should_stop, samples=smp,
                                start_fold=f_last)  # fmt: skip
            if len(fc.theta1):
                curves[(frac, "maximum_last")] = fc
    p6 = base.with_actuator(b=b_fractions[0] * L1, psi_d=math.radians(6.0))
    f6 = next((f for f in fams[b_fractions[0]].members[int(np.argmin(np.abs(psi - 6.0)))].folds
               if f.kind == "maximum"), None) if b_fractions[0] in fams else None  # fmt: skip
    b_curve = fold_curve_run(p6, "b", b_fractions[0] * L1, b_fractions[-1] * L1, "maximum",
                             unlock=smp.base.unlock_force, ds_max=0.1, should_stop=should_stop, samples=smp,
                             start_fold=f6)  # fmt: skip
    res = StudyResult(base, unlock, psi, fams, curves, b_curve, time.perf_counter() - t0, out_dir)
    if out_dir:
        _write(out_dir, res)
    res.elapsed_s = time.perf_counter() - t0
    return res
