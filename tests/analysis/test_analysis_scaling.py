"""The analysis gives the same numbers with its near-linear searches as with brute force.

Two kinds of check:

- Pinned metrics: logs of shipped examples, paper maneuvers and a varied 60 s run are
  stored in ``tests/data/analysis_runs.npz`` (so the check does not depend on the
  controller), and their metrics, computed with the brute-force analysis (every actual
  sample against every ideal sample, every lag of the grid evaluated), are pinned below.
  Both were produced at commit e7e18e2 (the analysis of 5263e73, brute force) with::

      python tests/analysis/test_analysis_scaling.py --record   # the logs, from the examples
      python tests/analysis/test_analysis_scaling.py --pin      # prints PINNED

- Brute-force references kept in this file (the straightforward O(N M) searches) against
  the fast searches of :mod:`wristdrake.analysis.metrics` on long random inputs.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import wristdrake.analysis.metrics as mut

DATA = Path(__file__).resolve().parents[1] / "data" / "analysis_runs.npz"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# The runs stored in DATA: example or paper maneuver name -> scenario file.
RECORDED = {
    "basic_coordinated": "basic_coordinated.yaml",
    "basic_resolved_rate": "basic_resolved_rate.yaml",
    "dead_band_1e-1": "dead_band.yaml#dead_band_1e-1",
    "theta4_limit_resolved_rate": "theta4_limit_resolved_rate.yaml",
    "combined_twist": "compare/combined_twist.yaml",
    "oblique_theta6_45": "compare/oblique_theta6_45.yaml",
    "pass_through": "compare/pass_through.yaml",
    # wristdrake.apps.bench.varied_maneuver(60.0) as at e7e18e2 (rotations about X6, Y6, Z6
    # and a diagonal at 0.15 rad/s, each undone by the next segment).
    "varied_60s": None,
}
METRICS = (
    "path_deviation_m",
    "final_deviation_m",
    "lag_s",
    "max_error_m",
    "orientation_error_deg",
    "completed",
    "stopped_by_joint_limit",
    "progress",
    "max_rate_ratio",
    "max_motion_ratio",
    "rate_reversals",
    "oscillation_time_s",
)

# Printed by --pin at commit e7e18e2 (the brute-force analysis), except
# orientation_error_deg: the angle between the same two hand orientations (each sample's
# and its nearest ideal one's), measured again with the package's one rotation_angle
# (atan2 of the skew part and the trace). The arccos the brute-force analysis used
# floored every angle at 1.2e-6 deg (2.1e-8 rad, its resolution near 1) and was off
# by up to 1e-10 relative at 0.03 deg; the values near 1e-10 deg are the poses'
# rounding (a hand on its ideal path), compared to 1e-9 deg.
PINNED = {
    "basic_coordinated": {
        "path_deviation_m": 2.3913493166164838e-08,
        "final_deviation_m": 2.3913493166164838e-08,
        "lag_s": 3.140883170172879,
        "max_error_m": 0.3463441538480854,
        "orientation_error_deg": 1.6625111645562007e-10,
        "completed": True,
        "stopped_by_joint_limit": True,
        "progress": 0.41451569734802457,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.5,
        "rate_reversals": [0, 0, 0, 0, 0, 0],
        "oscillation_time_s": None,
    },
    "basic_resolved_rate": {
        "path_deviation_m": 0.00010170814288903746,
        "final_deviation_m": 2.203108534854999e-05,
        "lag_s": 3.2030630494033963,
        "max_error_m": 0.3463441533157666,
        "orientation_error_deg": 0.030998852605896847,
        "completed": True,
        "stopped_by_joint_limit": True,
        "progress": 0.41451569952254763,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 2.0,
        "rate_reversals": [0, 0, 0, 6, 0, 6],
        "oscillation_time_s": 3.15625,
    },
    "dead_band_1e-1": {
        "path_deviation_m": 0.008861107190930662,
        "final_deviation_m": 0.008861107190930662,
        "lag_s": 2.3738351404984677,
        "max_error_m": 0.3462580282361769,
        "orientation_error_deg": 3.423900247726018,
        "completed": False,
        "stopped_by_joint_limit": False,
        "progress": 0.41475658519555825,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.013520150656504,
        "rate_reversals": [0, 0, 0, 0, 0, 1],
        "oscillation_time_s": None,
    },
    "theta4_limit_resolved_rate": {
        "path_deviation_m": 0.2540217570170808,
        "final_deviation_m": 0.24898143166316897,
        "lag_s": 3.2033140347314015,
        "max_error_m": 0.32268880964470137,
        "orientation_error_deg": 85.41990184384782,
        "completed": False,
        "stopped_by_joint_limit": False,
        "progress": 0.4144818535397032,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.999999459626764,
        "rate_reversals": [0, 0, 0, 6, 0, 6],
        "oscillation_time_s": 3.15625,
    },
    "combined_twist": {
        "path_deviation_m": 0.029841271643996286,
        "final_deviation_m": 0.029841271643996286,
        "lag_s": 3.339846877057596,
        "max_error_m": 0.18132659814819976,
        "orientation_error_deg": 14.556836908922467,
        "completed": False,
        "stopped_by_joint_limit": False,
        "progress": 0.5302709679073703,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.0,
        "rate_reversals": [0, 1, 1, 0, 0, 4],
        "oscillation_time_s": 3.125,
    },
    "oblique_theta6_45": {
        "path_deviation_m": 2.3912638662656004e-08,
        "final_deviation_m": 2.3912638662656004e-08,
        "lag_s": 0.5158831697892603,
        "max_error_m": 0.3463441528887084,
        "orientation_error_deg": 1.1923760759608818e-10,
        "completed": True,
        "stopped_by_joint_limit": True,
        "progress": 0.41451569870677185,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.49999999508387,
        "rate_reversals": [0, 0, 0, 0, 0, 0],
        "oscillation_time_s": None,
    },
    "pass_through": {
        "path_deviation_m": 8.541807207400691e-08,
        "final_deviation_m": 8.541807207400691e-08,
        "lag_s": 8.340622881753482e-05,
        "max_error_m": 0.33963030626931623,
        "orientation_error_deg": 2.360329386047594e-10,
        "completed": True,
        "stopped_by_joint_limit": True,
        "progress": 0.436332312999709,
        "max_rate_ratio": 1.0,
        "max_motion_ratio": 1.000000000000007,
        "rate_reversals": [0, 0, 0, 0, 0, 0],
        "oscillation_time_s": None,
    },
    "varied_60s": {
        "path_deviation_m": 0.001281126570541409,
        "final_deviation_m": 0.0010865546717136127,
        "lag_s": -0.015283015268900604,
        "max_error_m": 0.001281126570541409,
        "orientation_error_deg": 0.2771221721691926,
        "completed": True,
        "stopped_by_joint_limit": False,
        "progress": 1.0,
        "max_rate_ratio": 0.7111030810294953,
        "max_motion_ratio": 1.2077043165123253,
        "rate_reversals": [6, 13, 13, 12, 18, 16],
        "oscillation_time_s": None,
    },
}


def load_runs():
    data = np.load(DATA)
    runs = {}
    for name in RECORDED:
        runs[name] = dict(
            t=data[f"{name}/t"],
            q=data[f"{name}/q"],
            v=data[f"{name}/v"],
            tip=data[f"{name}/tip"],
            rate_limits=data[f"{name}/rate_limits"],
            lower=data[f"{name}/lower"],
            upper=data[f"{name}/upper"],
            period=float(data[f"{name}/period"]),
            duration=float(data[f"{name}/duration"]),
            segments=json.loads(str(data[f"{name}/segments"])),
        )
    return runs


def analyze_recorded(run):
    return mut.analyze_run(**run)


def _record():
    from wristdrake.apps import bench
    from wristdrake.scenarios import scenario as scen
    from wristdrake.simulation import runner as simulation

    arrays = {}
    for name, path in RECORDED.items():
        s = bench.varied_maneuver(60.0) if path is None else scen.load_scenario(EXAMPLES / path)
        log = simulation.simulate(s)
        for key in ("t", "q", "v", "tip", "rate_limits", "lower", "upper"):
            arrays[f"{name}/{key}"] = getattr(log, key)
        arrays[f"{name}/period"] = np.array(s.controller.period)
        arrays[f"{name}/duration"] = np.array(s.duration)
        arrays[f"{name}/segments"] = np.array(json.dumps(s.command_segments()))
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **arrays)


def _pin():
    out = {}
    for name, run in load_runs().items():
        m = analyze_recorded(run)
        out[name] = {k: getattr(m, k) for k in METRICS}
    print("PINNED = {")
    for name, m in out.items():
        print(f"    {name!r}: {{")
        for k, x in m.items():
            print(f"        {k!r}: {x!r},")
        print("    },")
    print("}")


@pytest.fixture(scope="module")
def recorded_metrics():
    return {name: analyze_recorded(run) for name, run in load_runs().items()}


@pytest.mark.parametrize("name", list(RECORDED))
def test_metrics_equal_the_brute_force_analysis(recorded_metrics, name):
    # The pinned numbers come from the brute-force searches (module docstring); the
    # near-linear searches find the same nearest points and the same lag.
    # Every figure to 1e-12 relative, or 1e-12 of its unit (m, deg) when smaller: a
    # distance of nanometres is the difference of coordinates of about a metre, so its
    # rounding is absolute, not relative (another CPU's BLAS moved a 24 nm deviation by
    # 2.6e-19 m, 1.1e-11 of it). The lag: its golden-section search ends with a bracket
    # of period / 2 x 0.618^40 (6.8e-11 s at 1/32 s), and the minimum of a smooth cost
    # is fixed by the cost's rounding only to about sqrt(eps) of the scale it varies on
    # (the period): 4 sqrt(eps) period, 1.9e-9 s at 1/32 s (another CPU's BLAS moved
    # the varied run's lag by 1.5e-10 s).
    m = recorded_metrics[name]
    period = load_runs()[name]["period"]
    lag_accuracy = max(period / 2 * mut.GOLDEN**40, 4 * math.sqrt(np.finfo(float).eps) * period)
    for key, expected in PINNED[name].items():
        actual = getattr(m, key)
        if key == "lag_s" and expected is not None:
            np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=lag_accuracy)
        elif key == "orientation_error_deg":
            np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-9, err_msg=key)
        elif isinstance(expected, float):
            np.testing.assert_allclose(actual, expected, rtol=1e-12, atol=1e-12, err_msg=key)
        else:  # per-joint lists were pinned as lists; the metrics hold tuples
            assert actual == (tuple(expected) if isinstance(expected, list) else expected), key


def first_part(run, duration):
    """The recorded ``run`` cut at ``duration`` (s): its samples and command up to then."""
    n = int(np.searchsorted(run["t"], duration, side="right"))
    out = dict(
        run, duration=duration, segments=[seg for seg in run["segments"] if seg[0] < duration]
    )
    for key in ("t", "q", "v", "tip"):
        out[key] = run[key][:n]
    return out


def test_work_grows_linearly_with_the_samples(monkeypatch):
    # Work, not time: the ideal poses the analysis evaluates and the (point, item)
    # distances its nearest-point searches compute, for the varied run's first 15 s
    # and all 60 s (4 x the samples). Brute force evaluated 5 N x N poses in the lag
    # search (about 16 x for 4 x) and N x M distances (16 x).
    counts = {"poses": 0, "items": 0}
    poses, leaf_items = mut.IdealMotion.poses, mut._BoxTree.leaf_items

    def counted_poses(self, times):
        counts["poses"] += np.size(times)
        return poses(self, times)

    def counted_leaf_items(self, leaves):
        counts["items"] += len(leaves) * mut.TREE_LEAF
        return leaf_items(self, leaves)

    monkeypatch.setattr(mut.IdealMotion, "poses", counted_poses)
    monkeypatch.setattr(mut._BoxTree, "leaf_items", counted_leaf_items)
    run = load_runs()["varied_60s"]
    work = []
    for duration in (15.0, 60.0):
        counts.update(poses=0, items=0)
        analyze_recorded(first_part(run, duration))
        work.append(dict(counts))
    assert work[1]["poses"] <= 5.0 * work[0]["poses"], work
    assert work[1]["items"] <= 5.0 * work[0]["items"], work


# Brute-force references: every point against every segment or sample.


def brute_distance_to_polyline(points, path):
    a = path[:-1]
    ab = path[1:] - a
    denom = np.einsum("ij,ij->i", ab, ab)
    out = np.empty(len(points))
    for k, x in enumerate(points):
        ax = x - a
        s = np.where(denom > 0, np.einsum("ij,ij->i", ax, ab) / np.where(denom > 0, denom, 1), 0)
        d = ax - np.clip(s, 0.0, 1.0)[:, None] * ab
        out[k] = math.sqrt(float(np.min(np.einsum("ij,ij->i", d, d))))
    return out


def brute_nearest_samples(points, reference):
    a = points.reshape(len(points), -1)
    b = reference.reshape(len(reference), -1)
    return np.array([int(np.argmin(np.sum((x - b) ** 2, axis=1))) for x in a])


def wandering_path(rng, n, *, step=1e-3):
    """A random walk that stops (repeated samples), jumps back onto itself and retraces."""
    path = np.cumsum(rng.normal(size=(n, 3)) * step, axis=0)
    path[n // 4 : n // 4 + n // 50] = path[n // 4]  # standing still: exact ties
    k = n // 2
    path[k : k + n // 10] = path[k - 1 : k - 1 - n // 10 : -1]  # back along itself
    path[-n // 20 :] = path[-n // 20]  # standing still at the end
    return path


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_distance_to_polyline_equals_brute_force_on_a_long_random_path(seed):
    rng = np.random.default_rng(seed)
    path = wandering_path(rng, 20000)
    # Points near the path, on it, at a vertex of a still stretch, and far from it.
    points = path[rng.integers(0, len(path), 1500)] + rng.normal(size=(1500, 3)) * 2e-3
    points[:20] = path[rng.integers(0, len(path), 20)]
    points[20:40] = rng.normal(size=(20, 3))
    points[40] = path[len(path) // 4]
    np.testing.assert_allclose(
        mut.distance_to_polyline(points, path),
        brute_distance_to_polyline(points, path),
        rtol=1e-12,
        atol=0,
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_nearest_samples_equal_brute_force_with_ties_to_the_first(seed):
    rng = np.random.default_rng(seed)
    path = wandering_path(rng, 20000)
    reference = np.stack([path, path + [0.0, 0.188, 0.0], 2.0 * path], axis=1)
    points = reference[rng.integers(0, len(path), 1500)] + rng.normal(size=(1500, 3, 3)) * 2e-3
    points[:20] = reference[len(path) // 4 + 3]  # on a still stretch: the first sample wins
    points[20:40] = rng.normal(size=(20, 3, 3))
    expected = brute_nearest_samples(points, reference)
    assert expected[0] == len(path) // 4
    np.testing.assert_array_equal(mut.nearest_samples(points, reference), expected)


def random_ideal(rng, duration, segment=2.0):
    segments = [
        (i * segment, list(np.concatenate([rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.03])))
        for i in range(int(duration // segment))
    ]
    q0 = np.radians([0.0, 30.0, 60.0, 10.0, 40.0, -20.0])
    return mut.IdealMotion(segments, q0)


@pytest.mark.parametrize("jitter", [False, True])
def test_lag_grid_search_equals_evaluating_every_shift(jitter):
    # The FFT screening finds the same grid point as evaluating the cost at all of them
    # (mut._lag_costs is the cost as evaluated by the brute-force estimate_lag), also
    # for sample times off the lattice of the grid's step.
    rng = np.random.default_rng(3)
    h = 1.0 / 32.0
    ideal = random_ideal(rng, 24.0)

    def points_at(times):
        Rs, ps = ideal.poses(times)
        return mut.hand_points(Rs, ps).reshape(len(times), -1)

    t = np.arange(577) * h
    if jitter:
        t[1:-1] += rng.uniform(-0.3, 0.3, len(t) - 2) * h
    actual = points_at(t - 1.3) + rng.normal(size=(len(t), 9)) * 1e-3
    span = t[-1] - t[0]
    grid = np.arange(-0.25 * span, span + h / 4, h / 4)
    expected = int(np.argmin(mut._lag_costs(grid, t, actual, points_at)))
    assert mut._lag_grid_argmin(grid, t, actual, points_at, h / 4) == expected
    # And the lag found is the delay, to the noise.
    np.testing.assert_allclose(mut.estimate_lag(t, actual, points_at, h), 1.3, atol=2e-3)


def test_lag_grid_search_with_an_ideal_standing_still():
    # A zero command while the hand moves: every shift costs exactly the same, and the
    # first grid point wins, as evaluating every shift gives; only a few are evaluated.
    rng = np.random.default_rng(5)
    h = 1.0 / 32.0
    ideal = mut.IdealMotion([(0.0, [0.0] * 6)], np.radians([0.0, 30.0, 60.0, 0.0, 30.0, 0.0]))

    def points_at(times):
        Rs, ps = ideal.poses(times)
        return mut.hand_points(Rs, ps).reshape(len(times), -1)

    t = np.arange(321) * h
    actual = points_at(t) + np.cumsum(rng.normal(size=(len(t), 9)) * 1e-3, axis=0)
    span = t[-1] - t[0]
    grid = np.arange(-0.25 * span, span + h / 4, h / 4)
    costs = mut._lag_costs(grid, t, actual, points_at)
    assert np.all(costs == costs[0])
    assert mut._lag_grid_argmin(grid, t, actual, points_at, h / 4) == 0


def test_ideal_poses_equal_one_segment_at_a_time():
    # IdealMotion.poses gathers every time's segment at once; twist_exp_many of each
    # segment from its start pose gives the same poses.
    rng = np.random.default_rng(4)
    ideal = random_ideal(rng, 20.0)
    times = np.sort(rng.uniform(-1.0, 22.0, 3000))
    Rs, ps = ideal.poses(times)
    for k in rng.integers(0, len(times), 50):
        tk = max(times[k], 0.0)
        i = int(np.searchsorted(ideal._starts, tk, side="right")) - 1
        R0, p0 = ideal._poses[i]
        dR, dp = mut.twist_exp(ideal._twists[i], tk - ideal._starts[i])
        np.testing.assert_allclose(Rs[k], R0 @ dR, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ps[k], p0 + R0 @ dp, rtol=0, atol=1e-14)


def test_golden_section_finds_the_minimum_of_a_parabola_per_element():
    # Minima at 0.3 and -1.2 (s); the bracket shrinks to 0.618^40 of its width.
    centre = np.array([0.3, -1.2])
    lo, hi = mut.golden_section(lambda x: (x - centre) ** 2, [0.0, -2.0], [1.0, 0.0])
    np.testing.assert_allclose(hi - lo, np.array([1.0, 2.0]) * mut.GOLDEN**40, rtol=1e-6)
    np.testing.assert_allclose(0.5 * (lo + hi), centre, atol=1e-8)


if __name__ == "__main__":
    if "--record" in sys.argv:
        _record()
    if "--pin" in sys.argv:
        _pin()
