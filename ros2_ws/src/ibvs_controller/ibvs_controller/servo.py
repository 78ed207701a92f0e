"""One step of the joint-space IBVS loop from matched stereo features (Eq. 10-34 put together).

Modes: ``stereo`` (stereo interaction matrix, depth from disparity every frame, Eq. 15-24) and ``mono``
(left camera only, Eq. 8-9, depth ``desired`` = the set-point's, ``constant`` or ``stereo`` = measured).
The interaction matrix is evaluated at the ``current`` features, the ``desired`` ones or their ``mean``.
Gain: constant, or adaptive in ViSP's form (large near the goal, smaller far, where the velocity limits
act anyway): ``lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf`` with ``x = ||e||_inf`` (px),
``l0 = lambda(0)``, ``linf = lambda(inf)`` and ``l0'`` the slope at 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibvs_controller.control_law import IbvsControlLaw, JointCommand, damped_pseudo_inverse
from ibvs_controller.interaction import IBVS_MODES, interaction_matrix, stack_features
from ibvs_controller.setpoint import SetPoint
from ibvs_controller.total_jacobian import total_jacobian
from ibvs_core.errors import IbvsInputError
from ibvs_core.features import StereoFeatures
from scara_description.camera import PinholeCamera
from scara_description.kinematics import JointLimits, ScaraKinematics

MODES = IBVS_MODES
MONO_DEPTHS = ("desired", "constant", "stereo")
INTERACTION_AT = ("current", "desired", "mean")


@dataclass(frozen=True)
class ServoSettings:
    """How the law is evaluated."""

    mode: str = "stereo"
    mono_depth: str = "desired"
    constant_depth: float = 0.25
    interaction_at: str = "current"
    gain: float = 0.8
    adaptive_gain: bool = True
    gain_at_zero: float = 8.0
    gain_at_infinity: float = 6.0
    gain_slope: float = 0.3
    damping: float = 0.0

    def __post_init__(self) -> None:
        for value, choices, name in ((self.mode, MODES, "mode"), (self.mono_depth, MONO_DEPTHS, "mono_depth"),
                                     (self.interaction_at, INTERACTION_AT, "interaction_at")):
            if value not in choices:
                raise IbvsInputError(f"{name} must be one of {choices}, got {value!r}")

    def gain_for(self, error_inf_norm: float) -> float:
        """lambda (1/s) for the largest error component ``||e||_inf`` (px)."""
        if not self.adaptive_gain:
            return self.gain
        span = self.gain_at_zero - self.gain_at_infinity
        if span <= 0.0:
            return self.gain_at_zero
        return span * float(np.exp(-self.gain_slope * error_inf_norm / span)) + self.gain_at_infinity


@dataclass(frozen=True)
class ServoStep:
    """A computed step: the command and the figures reported with it. ``joint_residual`` is the joint
    displacement that cancels the image's error, ``-J_T^+ e`` (one Gauss-Newton step of Eq. 34 with
    ``lambda dt = 1``): the joints of the image plus it are where the set-point is met, to within the
    linearisation, however far inside the convergence band the servo has stopped."""

    command: JointCommand
    error: np.ndarray
    max_point_error_px: float
    mean_point_error_px: float
    gain: float
    joint_residual: np.ndarray


def delay_gain_cap(delay: float) -> float:
    """The largest gain (1/s) of a proportional loop with a pure delay ``delay`` (s) that does not overshoot:
    ``1 / (e delay)`` (the critically damped ``x' = -k x(t - delay)``); no cap without a delay."""
    return float("inf") if delay <= 0.0 else 1.0 / (np.e * delay)


def features_usable(features: StereoFeatures, settings: ServoSettings) -> np.ndarray:
    """Which features the law can use: matched ones (stereo, or mono with measured depth), else those
    seen in the left image (mono)."""
    if settings.mode == "mono" and settings.mono_depth != "stereo":
        return np.isfinite(features.left).all(axis=1)
    return features.valid


def servo_step(features: StereoFeatures, setpoint: SetPoint, q: np.ndarray, settings: ServoSettings,
               kinematics: ScaraKinematics, camera: PinholeCamera, baseline: float, flange_to_camera: np.ndarray,
               period: float, target_feature_velocity: np.ndarray | None = None,
               integral_term: np.ndarray | None = None, horizon: float = 0.0,
               previous_velocity: np.ndarray | None = None, max_gain: float = float("inf")) -> ServoStep:
    """Joint velocities for the current features (raises IbvsInputError when one is not usable);
    ``target_feature_velocity`` (Eq. 30) and ``integral_term`` (Eq. 31) are in the layout of ``error``.

    The command acts ``horizon`` seconds after the image (the loop's latency): the error is taken at that
    moment, ``e(t + h) = e(t) + J_T q_dot_prev h`` (Eq. 29 integrated over h for the camera's own motion), from
    the joint velocities already commanded (``previous_velocity``: a Smith-predictor-like compensation of the
    delay). The part's motion over the horizon is the target predictor's: its features are predicted at
    the actuation time. The gain is at most ``max_gain`` (the loop's delay bounds it, see
    :func:`delay_gain_cap`)."""
    if len(features.ids) != setpoint.count:
        raise IbvsInputError(f"{len(features.ids)} features but the set-point has {setpoint.count}")
    usable = features_usable(features, settings)
    if not usable.all():
        raise IbvsInputError(f"features {np.flatnonzero(~usable).tolist()} not seen")
    mode = settings.mode
    error = stack_features(features.left, features.right, mode) - setpoint.feature_vector(mode)
    depth_now = features.points[:, 2]
    if mode == "mono":
        depth_now = {"desired": setpoint.points[:, 2], "stereo": depth_now,
                     "constant": np.full(setpoint.count, settings.constant_depth)}[settings.mono_depth]
    current = interaction_matrix(mode, features.left, features.right, depth_now, camera, baseline)
    if settings.interaction_at == "current":
        interaction = current
    else:
        desired = interaction_matrix(mode, setpoint.left, setpoint.right, setpoint.points[:, 2], camera, baseline)
        interaction = desired if settings.interaction_at == "desired" else 0.5 * (current + desired)
    jacobian = total_jacobian(interaction, kinematics, q, flange_to_camera)
    acting = error
    if horizon > 0.0 and previous_velocity is not None:
        acting = error + horizon * (jacobian @ previous_velocity)
    point_errors = np.linalg.norm(error.reshape(-1, 2), axis=1)
    gain = min(settings.gain_for(float(np.abs(acting).max())), max_gain)
    law = IbvsControlLaw(JointLimits.from_kinematics(kinematics), gain=gain, damping=settings.damping)
    command = law.joint_velocity(jacobian, acting, q, period, target_feature_velocity=target_feature_velocity,
                                 integral_term=integral_term)
    return ServoStep(command=command, error=error, max_point_error_px=float(point_errors.max()),
                     mean_point_error_px=float(point_errors.mean()), gain=gain,
                     joint_residual=-damped_pseudo_inverse(jacobian) @ error)
