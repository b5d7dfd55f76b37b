"""Where a listener hears a sound: the human localisation errors, seeded.

In the head frame (x right, y forward, z up; docs/conventions.md), a source at true azimuth ``a``
(positive right) and elevation ``e`` is heard at

- azimuth ``a + N(0, s_az(a))`` with ``s_az`` 2.5 deg straight ahead, 12 deg at the sides and
  6 deg straight behind, varying with ``|sin a|`` in between (errors of a few degrees in front,
  larger at the sides and behind: Mills 1958; Makous & Middlebrooks 1990);
- elevation ``e + N(0, 8 deg)`` (elevation is judged worse than azimuth);
- with probability ``front_back_p`` (4%) with the head still, mirrored front to back (``y -> -y``:
  the cone of confusion); a head turn of more than ``head_turn_resolves_deg`` since the last
  localisation of the same sound resolves it (Wallach 1940);
- at distance ``1.32 d^0.54`` times a log-normal factor (SD 0.3 in log): compressed, near
  sources overestimated and far ones underestimated (Zahorik, Brungart & Bronkhorst 2005).

All of it is drawn from the agent's own seeded stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validate import check_finite_array, check_nonnegative

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class HearingParams:
    """Hearing parameters (dB SPL, degrees, seconds)."""

    threshold_db: float = 20.0  # a quiet room's background: quieter sounds are not heard
    masking_db: float = 15.0  # a sound this much below a concurrent one is masked
    occluder_loss_db: float = 0.0  # per body or object on the way (0: free field, the default)
    az_sd_front_deg: float = 2.5
    az_sd_side_deg: float = 12.0
    az_sd_back_deg: float = 6.0
    el_sd_deg: float = 8.0
    front_back_p: float = 0.04
    head_turn_resolves_deg: float = 10.0
    distance_gain: float = 1.32
    distance_exponent: float = 0.54
    distance_log_sd: float = 0.3
    relocalise_s: float = 0.5  # a sound that lasts is heard again this often
    capture_db: float = 55.0  # at the ears: this loud (or unexpected and 10 dB less) turns the head
    orient_latency_s: float = 0.30  # sound to gaze onset (design default 250-350 ms; vision: 200)

    def __post_init__(self) -> None:
        for name in ("threshold_db", "masking_db", "occluder_loss_db", "capture_db"):
            v = float(check_finite_array(name, getattr(self, name), ()))
            object.__setattr__(self, name, v)
        for name in (
            "az_sd_front_deg",
            "az_sd_side_deg",
            "az_sd_back_deg",
            "el_sd_deg",
            "head_turn_resolves_deg",
            "distance_log_sd",
            "relocalise_s",
            "orient_latency_s",
        ):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        if not 0.0 <= float(self.front_back_p) <= 0.5:
            raise ValueError(f"front_back_p must be within [0, 0.5], got {self.front_back_p!r}")
        if not self.distance_gain > 0.0 or not 0.0 < self.distance_exponent <= 2.0:
            raise ValueError(
                f"distance_gain > 0 and 0 < distance_exponent <= 2 needed, got "
                f"{self.distance_gain!r}, {self.distance_exponent!r}"
            )
        if self.relocalise_s <= 0.0 or self.orient_latency_s > 5.0:
            raise ValueError(
                f"relocalise_s must be > 0 and orient_latency_s at most 5 s, got "
                f"{self.relocalise_s!r}, {self.orient_latency_s!r}"
            )


@dataclass(frozen=True)
class AuditoryObservation:
    """One localisation of one sound, in the head frame at ``time`` (rad, m, s, dB SPL).

    ``front_back_confused`` is the referee's record of a mirrored localisation, for evaluation;
    the agent's behaviour never reads it.
    """

    source_id: int
    source: str
    azimuth: float
    elevation: float
    distance: float
    time: float
    level_db: float
    kind: str
    front_back_confused: bool = False

    @property
    def p_in_head(self) -> np.ndarray:
        c = math.cos(self.elevation)
        return self.distance * np.array(
            [c * math.sin(self.azimuth), c * math.cos(self.azimuth), math.sin(self.elevation)]
        )


def azimuth_sd(azimuth: float, params: HearingParams) -> float:
    """SD of the azimuth error (rad) at a true azimuth (rad): front, side, back, by ``|sin a|``."""
    s = abs(math.sin(azimuth))
    edge = params.az_sd_front_deg if math.cos(azimuth) >= 0.0 else params.az_sd_back_deg
    return (edge + (params.az_sd_side_deg - edge) * s) * _DEG


def localise(
    p_in_head: np.ndarray,
    rng: np.random.Generator,
    params: HearingParams,
    *,
    time: float,
    level_db: float,
    kind: str = "other",
    source: str = "",
    source_id: int = 0,
    head_still: bool = True,
) -> AuditoryObservation:
    """Where the listener hears a source at ``p_in_head`` (m, head frame).

    ``head_still``: no head turn of more than ``head_turn_resolves_deg`` since this sound was last
    localised (a new sound: True), so a front-back confusion can happen.
    """
    p = check_finite_array("p_in_head", p_in_head, (3,))
    d = max(float(np.linalg.norm(p)), 1e-3)
    az = math.atan2(p[0], p[1])
    el = math.atan2(p[2], math.hypot(p[0], p[1]))
    z = rng.standard_normal(3)
    confused = bool(head_still and rng.random() < params.front_back_p)
    az_heard = az + z[0] * azimuth_sd(az, params)
    if confused:
        az_heard = math.pi - az_heard  # mirrored about the interaural axis (y -> -y)
    az_heard = math.atan2(math.sin(az_heard), math.cos(az_heard))
    el_heard = min(max(el + z[1] * params.el_sd_deg * _DEG, -0.5 * math.pi), 0.5 * math.pi)
    d_heard = params.distance_gain * d**params.distance_exponent * math.exp(z[2] * params.distance_log_sd)
    return AuditoryObservation(
        int(source_id),
        str(source),
        float(az_heard),
        float(el_heard),
        float(d_heard),
        float(time),
        float(level_db),
        kind,
        confused,
    )


def heard_covariance(obs: AuditoryObservation, params: HearingParams) -> np.ndarray:
    """The covariance (3, 3) of a heard place in the head frame, m**2: the localisation's own
    spread (azimuth SD at the heard azimuth, elevation SD, the distance's log-normal SD as a
    relative error) turned into metres across and along the heard direction. Front-back
    confusions are not in it (they are rare, and mirrored rather than spread)."""
    d = float(obs.distance)
    az, el = float(obs.azimuth), float(obs.elevation)
    ca, sa, ce, se = math.cos(az), math.sin(az), math.cos(el), math.sin(el)
    u = np.array([ce * sa, ce * ca, se])  # along the heard direction
    e_az = np.array([ca, -sa, 0.0])  # toward larger azimuth (to the right), horizontal
    e_el = np.array([-se * sa, -se * ca, ce])  # up, across the direction
    s_d = d * params.distance_log_sd
    s_az = max(d * ce, 1e-3) * azimuth_sd(az, params)
    s_el = d * params.el_sd_deg * _DEG
    B = np.stack([u, e_az, e_el], axis=1)
    return B @ np.diag([s_d * s_d, s_az * s_az, s_el * s_el]) @ B.T
