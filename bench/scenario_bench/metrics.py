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
- Beyond RMSE: the 95th percentile and the maximum of the translational error; the seconds more than 10 cm
  and 20 cm off (each estimate stands for the time to the next one, at most MAX_HOLD); covariance honesty:
  the share of estimates whose error lies inside the reported 95 % ellipse (x, y; honest: 90-98 %), and the
  "confidently wrong" seconds: more than 10 cm off while the reported sigma (the ellipse's larger semi-axis
  at one sigma) is below 2 cm.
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
MAX_HOLD = 1.0           # s an estimate stands for at most (gaps in the output do not count as off)
CHI2_2D_95 = 5.991464547107979   # chi-square quantile, 2 degrees of freedom, 0.95
WRONG_ERROR = 0.10       # m: "confidently wrong" is further off than this ...
WRONG_SIGMA = 0.02       # m: ... while the reported sigma is below this


@dataclass
class PoseErrors:
    t: np.ndarray
    trans: np.ndarray  # m
    rot: np.ndarray    # deg
    dxy: np.ndarray | None = None   # (N, 2) estimate minus truth in the map frame, m
    cov: np.ndarray | None = None   # (N, 3, 3) the estimates' reported covariance

    def select(self, mask) -> "PoseErrors":
        return PoseErrors(self.t[mask], self.trans[mask], self.rot[mask],
                          None if self.dxy is None else self.dxy[mask], None if self.cov is None else self.cov[mask])


@dataclass
class TrackingStats:
    rmse_trans_cm: float
    rmse_rot_deg: float
    mean_trans_cm: float
    max_trans_cm: float
    estimates: int
    lost_share: float  # share of estimates with an error above CONVERGED_WITHIN
    p95_trans_cm: float = math.nan
    over_10cm_s: float = math.nan
    over_20cm_s: float = math.nan
    inside_95: float = math.nan         # share of estimates inside their reported 95 % ellipse
    confidently_wrong_s: float = math.nan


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
    dxy = np.stack([est.x - ref.x, est.y - ref.y], axis=1)
    return PoseErrors(est.t, np.asarray(ape_t.error, float), np.asarray(ape_r.error, float), dxy, est.cov)


def hold_times(t: np.ndarray, max_hold: float = MAX_HOLD) -> np.ndarray:
    """How long each estimate stands: until the next one, at most max_hold (the last one: the median step)."""
    t = np.asarray(t, float)
    if len(t) == 0:
        return t
    dt = np.diff(t)
    last = float(np.median(dt)) if len(dt) else 0.0
    return np.minimum(np.concatenate([dt, [last]]), max_hold)


def honesty(err: PoseErrors) -> tuple[float, float]:
    """(share inside the reported 95 % ellipse, confidently wrong seconds); nan without covariances."""
    if err.cov is None or err.dxy is None or len(err.t) == 0:
        return math.nan, math.nan
    c = err.cov[:, :2, :2]
    det = c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] ** 2
    ok = np.isfinite(det) & (det > 0)
    d = err.dxy
    # Mahalanobis distance squared with the 2x2 inverse.
    m2 = np.full(len(d), np.inf)
    inv00, inv11, inv01 = c[ok, 1, 1] / det[ok], c[ok, 0, 0] / det[ok], -c[ok, 0, 1] / det[ok]
    m2[ok] = inv00 * d[ok, 0] ** 2 + 2 * inv01 * d[ok, 0] * d[ok, 1] + inv11 * d[ok, 1] ** 2
    inside = float(np.mean(m2 <= CHI2_2D_95))
    tr, dt = 0.5 * (c[:, 0, 0] + c[:, 1, 1]), 0.5 * (c[:, 0, 0] - c[:, 1, 1])
    sigma = np.sqrt(np.maximum(tr + np.sqrt(dt ** 2 + c[:, 0, 1] ** 2), 0.0))
    wrong = (err.trans > WRONG_ERROR) & (sigma < WRONG_SIGMA)
    return inside, float(np.sum(hold_times(err.t)[wrong]))


def tracking_stats(err: PoseErrors) -> TrackingStats | None:
    if len(err.t) == 0:
        return None
    hold = hold_times(err.t)
    inside, wrong = honesty(err)
    return TrackingStats(
        rmse_trans_cm=100 * math.sqrt(float(np.mean(err.trans ** 2))),
        rmse_rot_deg=math.sqrt(float(np.mean(err.rot ** 2))),
        mean_trans_cm=100 * float(np.mean(err.trans)),
        max_trans_cm=100 * float(np.max(err.trans)),
        estimates=int(len(err.t)),
        lost_share=float(np.mean(err.trans >= CONVERGED_WITHIN)),
        p95_trans_cm=100 * float(np.percentile(err.trans, 95)),
        over_10cm_s=float(np.sum(hold[err.trans > 0.10])),
        over_20cm_s=float(np.sum(hold[err.trans > 0.20])),
        inside_95=inside,
        confidently_wrong_s=wrong)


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
    return GlobalStats(True, tc - t_start, tracking_stats(err.select(after)))
