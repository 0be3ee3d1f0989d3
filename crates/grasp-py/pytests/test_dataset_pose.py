"""read_cornell / read_jacquard and grasp_pose from Python equal the Rust API's results."""
import json

import numpy as np
import pytest

import grasp_rs as g


def check_samples(ds, want):
    assert ds.ids == want["ids"]
    for i, w in enumerate(want["samples"]):
        s = ds[i]
        assert (s.id, s.object_id) == (w["id"], w["object_id"])
        assert list(s.rgb.shape) == w["rgb_shape"] and s.rgb.dtype == np.uint8
        assert int(s.rgb.sum(dtype=np.uint64)) == w["rgb_sum"]
        assert s.depth.dtype == np.float32 and s.depth.shape == s.rgb.shape[:2]
        assert float(np.sum(s.depth.ravel().astype(np.float64), dtype=np.float64)) == pytest.approx(w["depth_sum"], rel=1e-12)
        assert s.positives.tolist() == w["positives"] and s.negatives.tolist() == w["negatives"]
        assert (None if s.mask is None else int(s.mask.sum())) == w["mask_count"]
        assert np.allclose(g.corners_to_rects(s.positive_corners), s.positives, atol=1e-9)


def test_cornell_equals_rust(shared, reference):
    ds = g.read_cornell(shared / "datasets/cornell")
    assert len(ds) == 32 and ds.find("pcd0101") == 1 and ds.find("nope") is None
    check_samples(ds, reference["cornell"])
    assert ds[-1].id == ds.ids[-1]
    assert [s.id for s in ds][:3] == ds.ids[:3]
    with pytest.raises(IndexError):
        ds[32]


def test_jacquard_equals_rust(shared, reference):
    ds = g.read_jacquard(str(shared / "datasets/jacquard"))
    check_samples(ds, reference["jacquard"])
    assert ds[0].mask is not None and ds[0].mask.dtype == np.bool_


def test_reader_errors_name_the_file_and_line(tmp_path, shared):
    with pytest.raises(FileNotFoundError, match="missing data set folder"):
        g.read_cornell(tmp_path / "absent")
    with pytest.raises(ValueError, match="no Cornell samples found"):
        g.read_cornell(tmp_path)
    with pytest.raises(ValueError, match='depth must be "perfect" or "stereo"'):
        g.read_jacquard(shared / "datasets/jacquard", depth="fake")
    src = shared / "datasets/cornell/01"
    for suffix in ("r.png", "d.tiff", "cneg.txt"):
        (tmp_path / f"pcd0100{suffix}").write_bytes((src / f"pcd0100{suffix}").read_bytes())
    (tmp_path / "pcd0100cpos.txt").write_text("1 2\n3 4\n5 six\n7 8\n")
    with pytest.raises(ValueError, match=r"pcd0100cpos.txt, line 3: expected two numbers"):
        g.read_cornell(tmp_path)[0]


@pytest.fixture(scope="module")
def pose_fixture(shared):
    return json.loads((shared / "fixtures/pose.json").read_text())


def test_grasp_pose_equals_rust_and_the_fixture(pose_fixture, reference, tmp_path):
    ref = reference["pose"]  # the fixture's inputs as the Rust reference parsed them
    cam_path = tmp_path / "camera_info.yaml"
    cam_path.write_text(json.dumps(ref["camera_info"]))  # JSON is YAML
    cam = g.CameraInfo.from_yaml(cam_path)
    assert cam.width_px == 640 and cam.fx == ref["camera_info"]["camera_matrix"]["data"][0]
    tf_path = tmp_path / "robot_from_camera.json"
    tf_path.write_text(json.dumps({"matrix": ref["robot_from_camera"]}))
    tf = g.robot_from_camera(tf_path)
    assert np.allclose(tf, pose_fixture["robot_from_camera"], atol=1e-12)
    assert len(ref["cases"]) == len(pose_fixture["cases"])
    for i, (c, want) in enumerate(zip(pose_fixture["cases"], ref["cases"])):
        cam_arg = cam if i % 2 else cam_path  # a CameraInfo or a path
        gr = want["grasp"]
        # The matrix itself (the file's transform went through a quaternion: equal up to rounding).
        p = g.grasp_pose(gr["u"], gr["v"], gr["theta"], gr["width_px"], gr["depth_m"], cam_arg, ref["robot_from_camera"])
        for key in ("center_in_robot", "jaw_a_in_camera", "orientation_in_robot", "robot_from_grasp"):
            assert np.array_equal(p[key], np.array(want["pose"][key])), f"case {i} {key}"
        assert p["width_m"] == want["pose"]["width_m"]
        # And the independent fixture (OpenCV + numpy), within a micrometre.
        assert np.allclose(p["center_in_robot"], c["center_in_robot"], atol=1e-6)
        assert np.allclose(p["closing_axis_in_robot"], c["closing_axis_in_robot"], atol=1e-6)
        from_file = g.grasp_pose(gr["u"], gr["v"], gr["theta"], gr["width_px"], gr["depth_m"], cam, tf_path)
        assert np.allclose(from_file["robot_from_grasp"], p["robot_from_grasp"], atol=1e-12)


def test_pose_errors(pose_fixture, tmp_path):
    bad = tmp_path / "camera_info.yaml"
    bad.write_text("image_width: 640\nimage_height: [\n")
    with pytest.raises(ValueError, match=r"camera_info.yaml.*line"):
        g.CameraInfo.from_yaml(bad)
    with pytest.raises(FileNotFoundError, match="absent.yaml"):
        g.grasp_pose(1, 1, 0, 10, 0.5, tmp_path / "absent.yaml")
    not_rigid = np.eye(4)
    not_rigid[0, 0] = 2
    cam = tmp_path / "cam.yaml"
    cam.write_text(json.dumps(pose_fixture["camera_info"]))
    with pytest.raises(ValueError, match="robot_from_camera"):
        g.grasp_pose(300, 200, 0, 20, 0.5, cam, not_rigid)
    with pytest.raises(ValueError, match="depth_m must be a positive number"):
        g.grasp_pose(300, 200, 0, 20, -1.0, cam)
