# The Python module gives what the CLI gives: the same cfg, mapping, check report and
# output files, frames as numpy arrays, and the CLI's error messages as bvhfit.Error.
import json

import numpy as np
import pytest

import bvhfit

SOURCE = "bvh/assimp_cmu/01_01.bvh"
TARGET = "gltf/quaternius_cc0/RobotExpressive_robot.glb"


@pytest.fixture(scope="module")
def solved(shared):
    src = bvhfit.load_bvh(shared(SOURCE))
    rig = bvhfit.load_rig(shared(TARGET))
    m = bvhfit.map(src, rig)
    cfg = bvhfit.solve(src, rig, m)
    return src, rig, m, cfg


def test_solve_gives_the_cli_cfg_and_report(solved, shared, cli, tmp_path):
    src, rig, m, cfg = solved
    r = cli("solve", shared(SOURCE), shared(TARGET), "-o", str(tmp_path / "cli.cfg"),
            "--report", str(tmp_path / "cli.json"))
    assert r.returncode == 0, r.stderr
    assert cfg.text == (tmp_path / "cli.cfg").read_text()
    cfg.write(str(tmp_path / "py.cfg"))
    assert (tmp_path / "py.cfg").read_text() == cfg.text
    report = cfg.report
    expected = json.loads((tmp_path / "cli.json").read_text())
    for d in (report, expected):
        d.pop("solve_ms")  # wall time
    assert report == expected
    assert len(cfg) == len(report["bones"]) > 10


def test_map_is_the_cli_mapping(solved, shared, cli):
    src, rig, m, _ = solved
    r = cli("map", shared(SOURCE), shared(TARGET), "--json")
    assert r.returncode in (0, 1), r.stderr
    assert m.to_dict() == json.loads(r.stdout)
    assert m.pairs[0]["source_name"] == src.joint_names[m.pairs[0]["source"]]
    assert m.pairs[0]["target_name"] == rig.node_names[m.pairs[0]["target"]]


def test_apply_fills_numpy_arrays(solved):
    src, rig, _, cfg = solved
    frames = bvhfit.apply(src, rig, cfg)
    rot, tr = frames["rotations"], frames["translations"]
    assert rot.shape == (src.num_frames, len(rig.node_names), 4)
    assert tr.shape == (src.num_frames, len(rig.node_names), 3)
    assert rot.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(rot, axis=2), 1.0, atol=1e-9)
    node = frames["translation_node"]
    assert 0 <= node < len(rig.node_names)
    np.testing.assert_array_equal(frames["root_translation"], tr[:, node, :])
    assert np.ptp(frames["root_translation"], axis=0).max() > 0.1  # the walk moves
    # A slice is the same numbers as the whole.
    part = bvhfit.apply(src, rig, cfg, first=100, count=7)
    np.testing.assert_array_equal(part["rotations"], rot[100:107])
    with pytest.raises(bvhfit.Error, match="expected a range within"):
        bvhfit.apply(src, rig, cfg, first=src.num_frames, count=1)
    # A prepared plan fills caller-owned arrays, one frame at a time if need be.
    plan = bvhfit.prepare_apply(src, rig, cfg)
    assert (plan.num_frames, plan.num_nodes) == rot.shape[:2]
    buffer = np.zeros((1, plan.num_nodes, 4))
    for f in (0, 1234, plan.num_frames - 1):
        plan.apply_into(f, buffer)
        np.testing.assert_array_equal(buffer[0], rot[f])
    with pytest.raises(bvhfit.Error, match="writable C-contiguous float64"):
        plan.apply_into(0, np.zeros((1, plan.num_nodes, 4), dtype=np.float32))
    with pytest.raises(bvhfit.Error, match="writable C-contiguous float64"):
        plan.apply_into(0, np.zeros((1, plan.num_nodes, 3)))


def test_write_is_the_cli_apply(solved, shared, cli, tmp_path):
    src, rig, _, cfg = solved
    cfg.write(str(tmp_path / "walk.cfg"))
    r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
            "-o", str(tmp_path / "cli.bvh"))
    assert r.returncode == 0, r.stderr
    read = bvhfit.read_cfg(str(tmp_path / "walk.cfg"))  # what `apply --cfg` reads
    bvhfit.write(src, rig, read, str(tmp_path / "py.bvh"))
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    with pytest.raises(bvhfit.Error, match="unknown output format"):
        bvhfit.write(src, rig, cfg, str(tmp_path / "out.txt"))
    assert not (tmp_path / "out.txt").exists()


def test_feet_root_motion_and_torque_are_the_cli_apply(solved, shared, cli, tmp_path):
    src, rig, _, cfg = solved
    cfg.write(str(tmp_path / "walk.cfg"))
    read = bvhfit.read_cfg(str(tmp_path / "walk.cfg"))
    r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
            "-o", str(tmp_path / "cli.bvh"), "--feet", "plant", "--root-motion", "in-place")
    assert r.returncode == 0, r.stderr
    bvhfit.write(src, rig, read, str(tmp_path / "py.bvh"), feet="plant", root_motion="in-place")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    planted = bvhfit.apply(src, rig, read, feet="plant", root_motion="in-place")
    plain = bvhfit.apply(src, rig, read)
    assert not np.array_equal(planted["translations"], plain["translations"])
    plan = bvhfit.prepare_apply(src, rig, read, feet="plant", root_motion="in-place")
    np.testing.assert_array_equal(plan.apply()["rotations"], planted["rotations"])
    r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
            "-o", str(tmp_path / "cli.dsq"), "--torque", "tge")
    assert r.returncode == 0, r.stderr
    bvhfit.write(src, rig, read, str(tmp_path / "py.dsq"), torque="tge")
    assert (tmp_path / "py.dsq").read_bytes() == (tmp_path / "cli.dsq").read_bytes()
    with pytest.raises(bvhfit.Error) as info:
        bvhfit.write(src, rig, read, str(tmp_path / "bad.dsq"), torque="unreal")
    r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
            "-o", str(tmp_path / "bad.dsq"), "--torque", "unreal")
    assert r.returncode == 2 and r.stderr == f"bvhfit: {info.value}\n"
    with pytest.raises(bvhfit.Error, match="--feet plant with --classic"):
        bvhfit.apply(src, rig, read, feet="plant", classic=True)


def test_feet_none_and_follow_are_the_cli_apply(solved, shared, cli, tmp_path):
    src, rig, _, cfg = solved
    cfg.write(str(tmp_path / "walk.cfg"))
    read = bvhfit.read_cfg(str(tmp_path / "walk.cfg"))
    for feet, name in (("none", "none"), ("", "default")):
        extra = ["--feet", feet] if feet else []
        r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
                "-o", str(tmp_path / f"cli_{name}.bvh"), *extra)
        assert r.returncode == 0, r.stderr
    bvhfit.write(src, rig, read, str(tmp_path / "py_none.bvh"), feet="none")
    bvhfit.write(src, rig, read, str(tmp_path / "py_follow.bvh"), feet="follow")
    bvhfit.write(src, rig, read, str(tmp_path / "py_default.bvh"))
    assert (tmp_path / "py_none.bvh").read_bytes() == (tmp_path / "cli_none.bvh").read_bytes()
    assert (tmp_path / "py_follow.bvh").read_bytes() == (tmp_path / "cli_default.bvh").read_bytes()
    assert (tmp_path / "py_default.bvh").read_bytes() == (tmp_path / "cli_default.bvh").read_bytes()
    assert (tmp_path / "cli_none.bvh").read_bytes() != (tmp_path / "cli_default.bvh").read_bytes()
    with pytest.raises(bvhfit.Error, match="--feet follow with --classic"):
        bvhfit.apply(src, rig, read, feet="follow", classic=True)
    with pytest.raises(bvhfit.Error, match="--feet hold: expected none, follow or plant"):
        bvhfit.apply(src, rig, read, feet="hold")


def test_check_is_the_cli_check(solved, shared, cli, tmp_path):
    src, rig, _, cfg = solved
    cfg.write(str(tmp_path / "walk.cfg"))
    r = cli("check", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"), "--json")
    report = bvhfit.check(src, rig, str(tmp_path / "walk.cfg"))
    assert report["exit_code"] == r.returncode == 0
    assert report == json.loads(r.stdout)


def test_bad_bvh_is_a_parse_error_with_the_cli_message(shared, cli, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n")
    with pytest.raises(bvhfit.ParseError) as info:
        bvhfit.load_bvh(str(bad))
    e = info.value
    assert isinstance(e, bvhfit.Error)
    assert (e.file, e.line) == (str(bad), 4) and e.column > 0
    r = cli("solve", str(bad), shared(TARGET), "-o", str(tmp_path / "out.cfg"))
    assert r.returncode == 2
    assert r.stderr == f"bvhfit: {e}\n"
    assert e.message == str(e)


def test_other_errors(solved, shared, tmp_path):
    src, rig, _, _ = solved
    with pytest.raises(bvhfit.Error) as info:
        bvhfit.load_rig(str(tmp_path / "missing.glb"))
    assert info.value.file == str(tmp_path / "missing.glb") and info.value.line == 0
    assert not isinstance(info.value, bvhfit.ParseError)
    with pytest.raises(bvhfit.ParseError) as info:
        bvhfit.parse_cfg("# c\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;2;(0,x,0)\n", "hand.cfg")
    assert (info.value.file, info.value.line) == ("hand.cfg", 3)
    with pytest.raises(bvhfit.Error, match="MapOptions.overrides"):
        bvhfit.map(src, rig, overrides={"NoSuchBone": rig.node_names[0]})
    # A cfg `apply` refuses is bad input for check too: the error, and the report with it.
    hand = tmp_path / "hand.cfg"
    hand.write_text("# c\n0;99999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n")
    with pytest.raises(bvhfit.Error) as info:
        bvhfit.check(src, rig, str(hand))
    assert info.value.report["exit_code"] == 2
    assert info.value.file == str(hand)


def test_stride_is_the_cli_apply(solved, shared, cli, tmp_path):
    src, rig, _, cfg = solved
    cfg.write(str(tmp_path / "walk.cfg"))
    read = bvhfit.read_cfg(str(tmp_path / "walk.cfg"))
    r = cli("apply", shared(SOURCE), shared(TARGET), "--cfg", str(tmp_path / "walk.cfg"),
            "-o", str(tmp_path / "cli.bvh"), "--stride", "scaled")
    assert r.returncode == 0, r.stderr
    bvhfit.write(src, rig, read, str(tmp_path / "py.bvh"), stride="scaled")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    # --feet none: the legs as the rotations put them (the default, follow, turns them)
    scaled = bvhfit.apply(src, rig, read, stride="scaled", feet="none")
    strided = bvhfit.apply(src, rig, read, feet="none")
    np.testing.assert_array_equal(scaled["rotations"], strided["rotations"])  # the stride moves, never turns
    assert not np.array_equal(scaled["translations"], strided["translations"])
    with pytest.raises(bvhfit.Error):
        bvhfit.apply(src, rig, read, stride="glide")
