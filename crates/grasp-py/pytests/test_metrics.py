"""The metric from Python equals shapely's exact areas and the Rust API's numbers."""
import json
import math

import numpy as np
import pytest
import shapely

import grasp_rs as g


@pytest.fixture(scope="module")
def cases(shared):
    doc = json.loads((shared / "fixtures/rect_iou.json").read_text())
    assert len(doc["cases"]) >= 300
    return doc["cases"]


def shapely_iou(a, b):
    pa, pb = shapely.Polygon(a), shapely.Polygon(b)
    union = pa.union(pb).area
    return pa.intersection(pb).area / union if union > 0 else 0.0


def test_pair_iou_equals_shapely_on_the_fixture(cases):
    for i, c in enumerate(cases):
        got = g.iou(np.array(c["a"]), np.array(c["b"]))
        assert abs(got - c["iou"]) < 1e-9, f"case {i}: {got} vs fixture {c['iou']}"
        assert abs(got - shapely_iou(c["a"], c["b"])) < 1e-9, f"case {i}: differs from shapely here"


def test_angle_diff_equals_the_fixture(cases):
    for i, c in enumerate(cases):
        got = math.degrees(g.angle_diff(c["a"], c["b"]))
        assert abs(got - c["angle_diff_deg"]) < 1e-7, f"case {i}: {got} vs {c['angle_diff_deg']}"


def test_batch_calls_equal_the_pair_calls_and_rust(cases, reference):
    # The corners as the Rust reference parsed them (exactly the same floats).
    a = np.array([c["a"] for c in reference["iou"]])
    b = np.array([c["b"] for c in reference["iou"]])
    assert np.allclose(a, [c["a"] for c in cases], rtol=1e-15, atol=0)
    batch = g.iou_batch(a, b)
    assert batch.shape == (len(cases),) and batch.dtype == np.float64
    rust = np.array([r["iou"] for r in reference["iou"]])
    assert np.array_equal(batch, rust), "iou_batch differs from grasp_metrics::polygon_iou"
    angles = g.angle_diff_batch(a, b)
    assert np.array_equal(angles, np.array([r["angle_diff"] for r in reference["iou"]]))
    m = g.iou_matrix(a[:7], b[:5])
    assert m.shape == (7, 5)
    assert all(m[i, j] == g.iou(a[i], b[j]) for i in range(7) for j in range(5))


def test_rect_rows_and_corners_round_trip():
    rects = np.array([[100.0, 80.0, 0.4, 50.0, 20.0], [10.0, 20.0, -1.2, 8.0, 3.0]])
    corners = g.rects_to_corners(rects)
    assert corners.shape == (2, 4, 2)
    back = g.corners_to_rects(corners)
    assert np.allclose(back, rects, atol=1e-9)
    assert g.iou_batch(rects, corners).tolist() == pytest.approx([1.0, 1.0], abs=1e-12)
    # Shifted by half the length along the opening axis: IoU 1/3 (see grasp-metrics' tests).
    box = np.array([0.0, 0.0, 0.0, 4.0, 2.0])
    assert g.iou(box, box + [2, 0, 0, 0, 0]) == pytest.approx(1 / 3, abs=1e-15)


def test_bad_shapes_raise_value_errors():
    with pytest.raises(ValueError, match=r"expected a \(4, 2\) array"):
        g.iou(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"found shape \[2, 3\]"):
        g.iou_batch(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="pair them one to one"):
        g.iou_batch(np.zeros((2, 5)), np.zeros((3, 5)))


def test_evaluator_records_equal_rust(reference):
    lab = reference["labels"]
    ev = g.Evaluator(top_n=5)
    decoded = [g.Grasp(*d["rect"], quality=d["quality"]) for d in lab["decoded"]]
    gts = np.array(reference["cornell"]["samples"][0]["positives"])
    rec = ev.add_image(lab["sample"], decoded, gts)
    assert rec == lab["records"][0]
    assert len(ev) == 1 and ev.records == [rec]


def test_evaluator_sweeps_and_errors():
    gt = np.array([[50.0, 50.0, 0.0, 40.0, 20.0]])
    pred = np.array([[52.0, 50.0, math.radians(20), 40.0, 20.0], [50.0, 50.0, 0.0, 40.0, 20.0]])
    ev = g.Evaluator()
    r = ev.add_image("a", pred, gt)
    assert r["success"] and r["predictions"][0]["quality"] is None
    # Only the first prediction counts at top_n=1: 20 degrees off fails the 20, 15 and 10 degree sweeps.
    # 20 degrees is not strictly below 20.
    assert r["angle_success"] == [True, True, False, False, False]
    s = ev.summary()
    assert s["success_rate"] == 1.0 and s["angle_sweep"]["15"] == 0.0 and s["jaccard_sweep"]["0.25"] == 1.0
    with pytest.raises(ValueError, match="top_n must be at least 1"):
        g.Evaluator(top_n=0)
    with pytest.raises(ValueError, match="quality holds 1 values for 2 predictions"):
        ev.add_image("b", pred, gt, quality=[1.0])
    with pytest.raises(ValueError, match="boolean array"):
        ev.add_image("c", pred, gt, mask=np.zeros(5, bool))
