"""`mlg replay` of a two-stay gear (gears/dual_sidestay.toml) and of several bags together: the
recorded GearState.joint_names / joints are read per stay, stay 2 is drawn under world/gear/stay2
at the solver's kinematics of stay 2, and `mlg replay BAG1 BAG2 --save` writes one file holding
both bags' force series, labelled by the bags' file stems."""

from pathlib import Path

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
pytest.importorskip("rerun.chunk")
pytest.importorskip("mcap_ros2")

from conftest import record_sweep  # noqa: E402
from test_replay import Rrd  # noqa: E402

from mlg_ros.replay import viewer as rp  # noqa: E402
from mlg_solver.cli.main import main as mlg  # noqa: E402
from mlg_solver.gears.kinematics import P, kinematics  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DUAL = REPO / "gears" / "dual_sidestay.toml"


@pytest.fixture(scope="module")
def dual_gear():
    from mlg_solver.gears.gearfile import load_gear

    return load_gear(DUAL)


@pytest.fixture(scope="module")
def dual_bag(dual_gear, tmp_path_factory):
    from mlg_ros.nodes import compute

    d = tmp_path_factory.mktemp("dual")
    return record_sweep(compute.SweepSpec(kind="branch", params=dual_gear), d / "dual.mcap")


@pytest.fixture(scope="module")
def dual_rrd(dual_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp("dual_rrd") / "dual.rrd"
    assert mlg(["replay", str(dual_bag), "--save", str(out)]) == 0
    return Rrd(out)


def test_reader_keeps_every_stay(dual_bag, dual_gear):
    rec = rp.load_recording(dual_bag)
    (br,) = rec.branches
    assert br.n_stays == 2 and len(br.stay_joints) == 2
    np.testing.assert_array_equal(br.stay_joints[0], br.joints)  # stay 1: joint_o .. joint_e
    for k in (0, 1):
        kin = kinematics(br.theta1, P.of(dual_gear, k))
        want = np.stack([kin.joints[j] for j in "OABCDE"], axis=1)
        assert br.stay_joints[k].shape == (br.n, 6, 3)
        assert np.max(np.abs(br.stay_joints[k] - want)) < 1e-9
    # the mirror stay: A, C, D with X negated
    assert np.max(np.abs(br.stay_joints[1][:, 1:, 0] + br.stay_joints[0][:, 1:, 0])) < 1e-9


def test_one_stay_bag_has_one_stay(bags):
    (br,) = rp.load_recording(bags["branch"]).branches
    assert br.n_stays == 1 and np.array_equal(br.stay_joints[0], br.joints)


def test_stay2_drawn_at_the_solver_kinematics(dual_rrd, dual_bag, dual_gear):
    r = dual_rrd
    (br,) = rp.load_recording(dual_bag).branches
    for e in ("sidestay", "lockstay", "joints"):
        assert f"/world/gear/stay2/{e}" in r.entities
    assert "/world/traces/stay2" in r.entities and "/world/gear/sidestay" in r.entities
    k2 = kinematics(br.theta1, P.of(dual_gear, 1))
    k1 = kinematics(br.theta1, P.of(dual_gear, 0))
    J = np.array(r.t("/world/gear/stay2/joints", "Points3D:positions"), float)  # (n, 5, 3), float32
    want = np.stack([k2.joints[j] for j in "ABCDE"], axis=1)
    assert J.shape == want.shape and np.max(np.abs(J - want)) < 2e-6
    assert r.s("/world/gear/stay2/joints", "Points3D:labels") == [f"stay2.{j}" for j in "ABCDE"]
    side = np.array(r.t("/world/gear/stay2/sidestay", "LineStrips3D:strips"), float)  # (n, 2, 2, 3)
    lock = np.array(r.t("/world/gear/stay2/lockstay", "LineStrips3D:strips"), float)
    for strips, links in ((side, (("A", "C"), ("C", "B"))), (lock, (("D", "C"), ("D", "E")))):
        for i, (a, b) in enumerate(links):
            assert np.max(np.abs(strips[:, i, 0] - k2.joints[a])) < 2e-6
            assert np.max(np.abs(strips[:, i, 1] - k2.joints[b])) < 2e-6
    # stay 1 as before, at its own kinematics
    side1 = np.array(r.t("/world/gear/sidestay", "LineStrips3D:strips"), float)
    assert np.max(np.abs(side1[:, 0, 1] - k1.joints["C"])) < 2e-6
    # each stay in its own colours; stay 2's knee trace C
    for e in ("sidestay", "lockstay"):
        assert r.s(f"/world/gear/stay2/{e}", "LineStrips3D:colors") != r.s(f"/world/gear/{e}", "LineStrips3D:colors")
    traces = r.s("/world/traces/stay2", "LineStrips3D:strips")
    assert len(traces) == 4 and np.max(np.abs(np.array(traces[1], float) - k2.joints["C"])) < 2e-6
    assert r.s("/world/traces/stay2", "LineStrips3D:colors") != r.s("/world/traces", "LineStrips3D:colors")


def test_two_bags_in_one_file(bags, dual_bag, dual_gear, tmp_path, capsys):
    one, two = rp.load_recording(bags["branch"]), rp.load_recording(dual_bag)
    out = tmp_path / "compare.rrd"
    assert mlg(["replay", str(bags["branch"]), str(dual_bag), "--save", str(out)]) == 0
    assert "2 bags" in capsys.readouterr().out
    r = Rrd(out)
    assert len(r.recordings) == 1
    series = sorted({e.split("/")[3] for e in r.entities if e.startswith("/series/L_act/")})
    assert len(series) == 2 and series[0].startswith("branch__") and series[1].startswith("dual__")
    for key, rec in zip(series, (one, two)):
        F = np.array([v[0] for v in r.t(f"/series/F_act/{key}", "Scalars:scalars") if v is not None])
        np.testing.assert_allclose(F * 1e3, rec.branches[0].actuator_force, rtol=1e-14, atol=0)
        (strip,) = r.s(f"/plots/force_length/curves/{key}", "LineStrips2D:strips")
        xy = r.axes("force_length").from_view(np.array(strip, float))
        np.testing.assert_allclose(xy[:, 1], rec.branches[0].actuator_force / 1e3, atol=1e-3)
    labels = [r.s(f"/plots/force_length/curves/{k}", "LineStrips2D:labels")[0] for k in series]
    assert labels == ["branch", "dual"]  # each bag's lone branch named by the bag's file stem
    colours = [r.s(f"/plots/force_length/curves/{k}", "LineStrips2D:colors") for k in series]
    assert colours[0] != colours[1]
    assert {f"/plots/force_length/cursor/{k}" for k in series} <= r.entities
    assert {f"/plots/force_length/efficiency/{k}" for k in series} <= r.entities  # one rectangle per bag
    # every bag's gear in 3D: the first at world/gear, the second (two stays) at world/dual/gear,
    # at its own kinematics in its frame, moved along Y (beside it, seen from -X) clear of the first gear's box
    assert "/world/gear/sidestay" in r.entities and not any(e.startswith("/world/gear/stay2") for e in r.entities)
    (br,) = two.branches
    k2 = kinematics(br.theta1, P.of(dual_gear, 1))
    J = np.array(r.t("/world/dual/gear/stay2/joints", "Points3D:positions"), float)
    J = J[[i for i, v in enumerate(r.t("/world/dual/gear/stay2/joints", "Points3D:positions")) if v is not None]]
    assert np.max(np.abs(J - np.stack([k2.joints[j] for j in "ABCDE"], axis=1))) < 2e-6
    (dx, dy, dz) = r.s("/world/dual", "Transform3D:translation")[0]
    from mlg_ros.replay import scene3d

    lo1, hi1 = scene3d.extent(one.branches[0], one.L1, one.wheel_radius)
    lo2, _ = scene3d.extent(br, two.L1, two.wheel_radius)
    assert dx == dz == 0 and abs(dy + lo2[1] - (hi1[1] + scene3d.BAG_GAP)) < 1e-5
    assert r.s("/world/dual/name", "Points3D:labels") == ["dual"]
    assert "branch.mcap + dual.mcap" in r.s("/notes", "TextDocument:text")[0]
