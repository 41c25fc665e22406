"""The paper's metrics: absolute pose error (evo APE, no alignment: the map frame is absolute) and, for
global localization, convergence.

Definitions (bench/README.md):
- Errors are taken at the estimate's stamps against the ground truth interpolated there (the truth is
  recorded at every scan and odometry tick, so the interpolation spans at most 20 ms).
- Tracking: translational RMSE [cm] and rotational RMSE [deg] over all estimates within the sequence.
- Converged: the first estimate time t_c from which the translational error stays below 0.5 m for at
  least 2 s (every estimate in [t_c, t_c + 2 s] below, and the estimates reach t_c + 2 s).
- Global localization succeeds if t_c falls within the first 95 % of the sequence; its convergence time is
  t_c minus the sequence's start; its tracking RMSE counts the estimates from t_c on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from evo.core import metrics

from .trajectories import Traj2D

CONVERGED_WITHIN = 0.5   # m
CONVERGED_FOR = 2.0      # s
SUCCESS_WITHIN = 0.95    # share of the sequence


@dataclass
class PoseErrors:
    t: np.ndarray
    trans: np.ndarray  # m
    rot: np.ndarray    # deg


@dataclass
class TrackingStats:
    rmse_trans_cm: float
    rmse_rot_deg: float
    mean_trans_cm: float
    max_trans_cm: float
    estimates: int
    lost_share: float  # share of estimates with an error above CONVERGED_WITHIN


def pose_errors(truth: Traj2D, estimate: Traj2D) -> PoseErrors:
    """Per-estimate errors with evo's APE (translation part, rotation angle), no alignment."""
    est = estimate.within(truth)
    if len(est) == 0:
        return PoseErrors(np.array([]), np.array([]), np.array([]))
    ref = truth.at(est.t)
    pair = (ref.to_evo(), est.to_evo())
    ape_t = metrics.APE(metrics.PoseRelation.translation_part)
    ape_t.process_data(pair)
    ape_r = metrics.APE(metrics.PoseRelation.rotation_angle_deg)
    ape_r.process_data(pair)
    return PoseErrors(est.t, np.asarray(ape_t.error, float), np.asarray(ape_r.error, float))


def tracking_stats(err: PoseErrors) -> TrackingStats | None:
    if len(err.t) == 0:
        return None
    return TrackingStats(
        rmse_trans_cm=100 * math.sqrt(float(np.mean(err.trans ** 2))),
        rmse_rot_deg=math.sqrt(float(np.mean(err.rot ** 2))),
        mean_trans_cm=100 * float(np.mean(err.trans)),
        max_trans_cm=100 * float(np.max(err.trans)),
        estimates=int(len(err.t)),
        lost_share=float(np.mean(err.trans >= CONVERGED_WITHIN)))


def evo_rmse(truth: Traj2D, estimate: Traj2D) -> tuple[float, float]:
    """(translational RMSE [m], rotational RMSE [deg]) as evo's APE statistics report them."""
    est = estimate.within(truth)
    ref = truth.at(est.t)
    out = []
    for rel in (metrics.PoseRelation.translation_part, metrics.PoseRelation.rotation_angle_deg):
        ape = metrics.APE(rel)
        ape.process_data((ref.to_evo(), est.to_evo()))
        out.append(float(ape.get_statistic(metrics.StatisticsType.rmse)))
    return out[0], out[1]


def convergence_time(t: np.ndarray, trans: np.ndarray, threshold: float = CONVERGED_WITHIN,
                     hold: float = CONVERGED_FOR) -> float | None:
    """t_c as defined above, or None."""
    t = np.asarray(t, float)
    bad = np.asarray(trans, float) >= threshold
    if len(t) == 0:
        return None
    # Time of the next bad estimate at or after each index.
    next_bad = np.full(len(t), math.inf)
    nb = math.inf
    for i in range(len(t) - 1, -1, -1):
        if bad[i]:
            nb = t[i]
        next_bad[i] = nb
    ok = (~bad) & (next_bad > t + hold) & (t[-1] >= t + hold)
    idx = np.nonzero(ok)[0]
    return float(t[idx[0]]) if len(idx) else None


@dataclass
class GlobalStats:
    converged: bool
    convergence_time_s: float | None   # from the sequence start
    tracking: TrackingStats | None     # after convergence


def global_stats(err: PoseErrors, t_start: float, t_end: float) -> GlobalStats:
    tc = convergence_time(err.t, err.trans)
    if tc is None or tc - t_start > SUCCESS_WITHIN * (t_end - t_start):
        return GlobalStats(False, None if tc is None else tc - t_start, None)
    after = err.t >= tc
    return GlobalStats(True, tc - t_start, tracking_stats(PoseErrors(err.t[after], err.trans[after], err.rot[after])))
