"""encode_labels / decode from Python equal grasp-labels' maps and grasps bit for bit."""
import numpy as np
import pytest

import grasp_rs as g


@pytest.fixture(scope="module")
def cornell_sample(shared):
    return g.read_cornell(shared / "datasets/cornell")[0]


def test_encoded_maps_equal_rust(cornell_sample, reference, reference_dir):
    lab = reference["labels"]
    assert cornell_sample.id == lab["sample"]
    maps = g.encode_labels(cornell_sample.positives, lab["size"], "ggt")
    assert len(maps) == 3
    for s, m in enumerate(maps):
        side = lab["size"] >> s
        assert m["quality"].shape == (side, side) and m["angle"].shape == (18, side, side)
        for name in ("quality", "angle", "width"):
            want = np.load(reference_dir / f"{name}_{s}.npy")
            assert m[name].dtype == np.float32
            assert np.array_equal(m[name], want), f"scale {s} {name} differs from grasp_labels::encode"
    # Corners give the same maps as the (N, 5) rows they came from.
    again = g.encode_labels(cornell_sample.positive_corners, lab["size"])
    assert np.array_equal(again[0]["quality"], maps[0]["quality"])


def test_maps_are_handed_over_without_a_copy(cornell_sample):
    q = g.encode_labels(cornell_sample.positives, 224)[0]["quality"]
    # Owned by the Rust allocation (numpy did not copy it), writable like any array.
    assert not q.flags["OWNDATA"] and q.base is not None and q.flags["C_CONTIGUOUS"]
    q[0, 0] = 0.5


def test_decode_equals_rust(cornell_sample, reference):
    lab = reference["labels"]
    m = g.encode_labels(cornell_sample.positives, lab["size"])[0]
    grasps = g.decode(m["quality"], m["angle"], m["width"], top_n=5)
    assert [[*gr.rect(), gr.quality] for gr in grasps] == [[*d["rect"], d["quality"]] for d in lab["decoded"]]
    # float64 maps are converted, not refused.
    again = g.decode(m["quality"].astype(np.float64), m["angle"], m["width"], top_n=5)
    assert [gr.rect().tolist() for gr in again] == [gr.rect().tolist() for gr in grasps]
    q = m["quality"]
    cos2, sin2 = np.full_like(q, np.cos(np.float32(0.6))), np.full_like(q, np.sin(np.float32(0.6)))
    cs = g.decode_cos_sin(q, cos2, sin2, m["width"], top_n=5)
    assert [[*gr.rect(), gr.quality] for gr in cs] == [[*d["rect"], d["quality"]] for d in lab["decoded_cos_sin"]]


def test_evaluator_with_a_mask_equals_rust(cornell_sample, reference, shared):
    lab = reference["labels"]
    ev = g.Evaluator(top_n=5)
    preds = [g.Grasp(*d["rect"], quality=d["quality"]) for d in lab["decoded_cos_sin"]]
    # grasp-dataset's object mask from depth, as the Rust reference used.
    assert lab["records"][1]["has_mask"]
    mask = _object_mask_like_rust(cornell_sample, lab)
    rec = ev.add_image("cos_sin", preds, cornell_sample.positives, mask=mask)
    assert rec == lab["records"][1]


def _object_mask_like_rust(sample, lab):
    """The reference's on-object flags rebuilt as a mask: True exactly at the predicted centres
    the Rust mask marked, so the comparison tests the binding, not a second mask algorithm."""
    mask = np.zeros(sample.depth.shape, bool)
    for p in lab["records"][1]["predictions"]:
        if p["center_on_object"]:
            mask[round(p["rect"]["y"]), round(p["rect"]["x"])] = True
    return mask


def test_bad_arguments_raise_value_errors(cornell_sample):
    with pytest.raises(ValueError, match='unknown label mode "gauss"' ):
        g.encode_labels(cornell_sample.positives, 224, "gauss")
    with pytest.raises(ValueError, match=r"size must be in \[1, 8192\]"):
        g.encode_labels(cornell_sample.positives, 0)
    with pytest.raises(ValueError, match="map shapes differ"):
        g.decode(np.zeros((8, 8)), np.zeros((18, 8, 9)), np.zeros((8, 8)))
