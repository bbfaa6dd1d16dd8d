"""Saxena 2008's detectors (grasplib.saxena2008): Eq. 2's score, the image-only and cloud-only ablations, the
training labels."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import log_expit

from grasplib import evaluate, metrics
from grasplib import rectangles as rect
from grasplib import saxena2008 as S
from grasplib import saxena2008_sampling as sampling
from grasplib.features import saxena as cloud
from grasplib.sim import dataset

SCENES = ["single_0003", "single_0005", "single_0009", "single_0035"]


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    base = tmp_path_factory.mktemp("saxena")
    out = dataset.export_scenes(SCENES, base)
    by = {f.meta["scene"]: f for f in evaluate.sim_frames(out)}
    return [by[n] for n in SCENES]


@pytest.fixture(scope="module")
def fitted(frames, tmp_path_factory):
    empty = tmp_path_factory.mktemp("no_labels")  # no physics labels: the rectangles' grades train the cloud term
    full = S.Saxena2008Parallel(points=4, samples=10, labels_folder=str(empty)).fit(frames[:3])
    image = S.Saxena2008ImageOnly(points=4, labels_folder=str(empty)).fit(frames[:3])
    return full, image


def test_the_score_is_the_log_of_both_terms_and_every_configuration_is_feasible(frames, fitted):
    det, _ = fitted
    f = frames[3]
    d = det.detect(f)
    assert len(d) == d.meta["configurations"] > 0 and d.poses is not None
    assert set(d.meta["timing_ms"]) == {"table", "image", "samples", "cloud", "output"}  # bench detect's parts
    down, offset = det.table(f)
    top = det.image.top_points(f, det.points, det.separation_px, det.above_table(f, (down, offset)))
    # every pose's position is one of the image term's points, and each point is above the table
    seeds = np.array([p.position for p in d.poses])
    which = np.argmin(np.linalg.norm(seeds[:, None] - top.points[None], axis=2), axis=1)
    assert np.allclose(seeds, top.points[which])
    assert np.all(offset - top.points @ down >= S.MIN_HEIGHT - 1e-9)
    # the scores recomputed from the configurations: log P(y | alpha, I) of the point + log P(y | alpha, R)
    s = det.configurations(f, top.points, det.samples, np.random.default_rng([det.seed, 1]), (down, offset))
    X = cloud.features(cloud.prepare(f, pixel_step=S.CLOUD_PIXEL_STEP), s.configurations)
    m = det.model
    want = np.log(top.probability[s.point]) + log_expit(((X - m["mean"]) / m["scale"]) @ m["coef"]
                                                        + m["intercept"][0])
    assert np.allclose(d.scores, np.sort(want)[::-1], atol=1e-9)
    k = int(np.argmax(want))
    assert np.allclose(d.poses[0].approach, s.configurations.approach[k])
    assert np.allclose(d.poses[0].closing, s.configurations.closing[k])
    assert np.all(sampling.feasible(s.configurations, down, offset))
    # the image rectangle is the configuration's projection (the hand centre's, not the seed point's)
    assert np.allclose(d.corners[0], rect.centre_to_corners(sampling.image_rectangle(s.configurations, f.K))[k])


def test_the_image_only_baseline_approaches_straight_down_one_configuration_a_point(frames, fitted):
    _, det = fitted
    f = frames[3]
    d = det.detect(f)
    down, _ = det.table(f)
    assert 0 < len(d) <= det.points
    assert all(np.allclose(p.approach, down) for p in d.poses)
    # ranked by the image term alone: its probabilities' order
    top = det.image.top_points(f, det.points, det.separation_px, det.above_table(f, det.table(f)))
    assert np.all(np.diff(d.scores) <= 0)
    assert set(np.round(np.exp(d.scores), 9)) <= set(np.round(top.probability, 9))


def test_the_cloud_only_variant_scores_by_the_cloud_alone_about_uniform_above_table_points(frames, tmp_path):
    det = S.Saxena2008CloudOnly(points=4, samples=10, labels_folder=str(tmp_path)).fit(frames[:3])
    assert not det.image.fitted and "image" not in det.summary
    f = frames[3]
    d = det.detect(f)
    plane = det.table(f)
    allowed = det.above_table(f, plane)
    top = S.uniform_points(f, det.points, det.separation_px, det.image.config.stride_px,
                           np.random.default_rng([det.seed, 2]), allowed)
    assert len(top.points) == det.points and np.all(top.probability == 1.0)
    px = top.pixels.astype(int)
    assert allowed[px[:, 1], px[:, 0]].all()
    assert np.all(np.hypot(*(top.pixels[:, None] - top.pixels[None]).T)[~np.eye(len(px), dtype=bool)]
                  >= det.separation_px)
    s = det.configurations(f, top.points, det.samples, np.random.default_rng([det.seed, 1]), plane)
    assert np.allclose(d.scores, np.sort(det.cloud_log_probability(f, s.configurations))[::-1], atol=1e-9)
    again = models_round_trip(det)
    assert np.allclose(again.detect(f).scores, d.scores)


def models_round_trip(det):
    arrays, meta = det.state()
    return type(det).from_state(arrays, meta)


def test_rectangle_labels_are_good_only_across_a_positive_and_from_the_camera(frames, fitted):
    det, _ = fitted
    f = frames[0]
    configs, good, source = det.training_configurations(f)
    assert source == "rectangles" and len(configs) == len(good) and good.any() and not good.all()
    params = sampling.image_rectangle(configs, f.K)
    matches = np.array([metrics.cornell_matches(c, f.positives).any() for c in rect.centre_to_corners(params)])
    from_camera = configs.approach[:, 2] >= np.cos(S.RECTANGLE_TILT)
    assert np.array_equal(good, matches & from_camera)
    assert (matches & ~from_camera).any(), "a side approach over a labelled rectangle is not taken as good"


def test_training_without_good_configurations_is_refused_with_the_counts(frames, tmp_path):
    f = frames[0]
    bare = [type(f)(**{**f.__dict__, "positives": f.positives[:0]})]
    with pytest.raises(ValueError):
        S.Saxena2008Parallel(points=2, samples=4, labels_folder=str(tmp_path)).fit(bare)


def test_another_method_s_contact_pairs_are_scored_as_the_configurations_closing_on_them(frames, fitted):
    from grasplib import le2010_offline as offline
    from grasplib.features import le as le_features

    det, _ = fitted
    f = frames[3]
    d = det.detect(f)
    centre = np.rint(rect.corners_to_centre(d.corners[:1])[0, :2])
    contacts = np.array([[centre - [6, 0], centre + [6, 0]], [centre - [0, 5], centre + [0, 5]],
                         [centre, centre]])  # coincident contacts: no closing line, ranked last
    q = SimpleNamespace(scene=f.meta["scene"], contacts=contacts, g=np.array([1, 0, 0]))
    (s,) = offline.saxena_scores(det, [f], [q])
    near = le_features.nearest_depth_map(np.asarray(f.depth_as("z"), float), 2)
    P = le_features.contact_points(near, f.K, contacts[:2])
    configs = sampling.contact_pair_configurations(P[:, 0], P[:, 1], [0.0, 0.0, 1.0])
    want = det.image_log_probability(f, contacts[:2].mean(axis=1)) + det.cloud_log_probability(f, configs)
    assert np.allclose(s[:2], want) and s[2] < s[:2].min()
    # the image term at a pixel is the probability map's value at the nearest grid pixel
    pm = det.image.probability_map(f)
    r, c = np.searchsorted(pm.rows, centre[1] - 1), np.searchsorted(pm.cols, centre[0] - 1)
    px = np.array([[pm.cols[c], pm.rows[r]]], float)
    assert np.allclose(np.exp(det.image_log_probability(f, px)), pm.prob[r, c])


def test_the_three_finger_detector_gives_each_pose_its_spread(frames, tmp_path):
    det = S.Saxena2008ThreeFinger(points=3, samples=6, labels_folder=str(tmp_path)).fit(frames[:3])
    assert det.model["coef"].shape == (len(cloud.feature_names("three-finger")),)
    f = frames[3]
    d = det.detect(f)
    assert len(d) > 0 and d.spreads is not None and len(d.spreads) == len(d.poses) == len(d)
    s = det.configurations(f, det.image.top_points(f, det.points, det.separation_px,
                                                   det.above_table(f, det.table(f))).points,
                           det.samples, np.random.default_rng([det.seed, 1]), det.table(f))
    lo, hi = sampling.SamplingConfig().spread
    assert np.all((d.spreads >= lo) & (d.spreads <= hi)) and set(np.round(d.spreads, 9)) <= set(
        np.round(s.configurations.spread, 9))
    assert d.poses[0].jaw == cloud.DEFAULT.volume("three-finger").finger_width
    assert d[1:3].spreads.tolist() == d.spreads[1:3].tolist()  # slicing keeps them
