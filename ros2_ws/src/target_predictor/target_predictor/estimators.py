"""Target-motion estimators on the table plane: none, KF, EKF (the paper's Eq. 35-39), RLS, CA, IMM and OU.

Each estimator tracks one point of the target on the table plane, ``(x, y)`` in metres in the robot's base
frame, from time-stamped measurements (the triangulated feature mapped through forward kinematics), and
predicts its position and velocity at any later time. On the table the part's own motion is simple
(straight lines, arcs), free of the camera's ego-motion, which is why the estimation happens there and not
in the image (the image motion is target motion plus the motion the camera's twist causes, Eq. 32).

Each measurement comes with its covariance (the tracker propagates the pixel noise through the
triangulation and the camera pose, so it follows the depth) or, without one, ``measurement_std`` per axis.
Common behaviour: predictions through gaps follow the stamps; a measurement whose innovation fails the
gate is rejected (an outlier) and counted; ``max_rejections`` rejections in a row are a manoeuvre the
model cannot follow (a reversal, a part put down elsewhere), and the track restarts from the latest
measurement; after ``loss_timeout`` seconds without an accepted measurement the estimator resets.
filterpy provides the KF/EKF algebra; measurements are passed as (2, 1) arrays.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import ExtendedKalmanFilter, IMMEstimator, KalmanFilter

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array

ESTIMATORS = ("none", "kf", "ekf", "rls", "ca", "imm", "ou")
MANOEUVRE_GATE = 60.0


@dataclass(frozen=True)
class EstimatorSettings:
    """Noise and gating of the estimators (SI units)."""

    measurement_std: float = 0.0005
    pixel_std: float = 0.45
    acceleration_std: float = 0.05
    turn_acceleration_std: float = 5.0
    gate: float = MANOEUVRE_GATE
    loss_timeout: float = 0.5
    forgetting: float = 0.8
    max_rejections: int = 3
    jerk_std: float = 0.002
    manoeuvre_jerk_std: float = 0.03
    jump_acceleration_std: float = 1.0
    mode_switch_probability: float = 0.08
    velocity_std: float = 0.008
    velocity_correlation_time: float = 0.06


@dataclass(frozen=True)
class Update:
    """What one measurement did: accepted or rejected as an outlier, and its normalized innovation."""

    accepted: bool
    innovation: np.ndarray
    nis: float


class _Base:
    """Bookkeeping shared by every estimator: timestamps, gating, loss timeout, reset count."""

    def __init__(self, settings: EstimatorSettings) -> None:
        self.settings = settings
        self.resets = 0
        self.rejected = 0
        self.consecutive_rejections = 0
        self.last_time: float | None = None
        self.last_accepted: float | None = None
        self._fixed_noise = np.eye(2) * settings.measurement_std ** 2
        self._r = self._fixed_noise

    @property
    def initialized(self) -> bool:
        """True once a measurement has been accepted since the last reset."""
        return self.last_accepted is not None

    def reset(self) -> None:
        """Forget the track (the next measurement starts a new one)."""
        self.resets += 1
        self.last_time = self.last_accepted = None
        self.consecutive_rejections = 0
        self._reset()

    def update(self, t: float, measurement: np.ndarray, covariance: np.ndarray | None = None) -> Update:
        """Fold in the position ``measurement`` (2,) taken at time ``t`` (s), of ``covariance`` (2, 2) (m^2; by
        default ``measurement_std`` squared per axis)."""
        z = as_finite_array("measurement", measurement, (2,))
        self._r = self._fixed_noise if covariance is None else \
            as_finite_array("measurement covariance", covariance, (2, 2))
        if self.last_time is not None and t < self.last_time:
            raise IbvsInputError(f"measurement at {t:.6f} s is older than the last one ({self.last_time:.6f} s)")
        if self.last_accepted is not None and t - self.last_accepted > self.settings.loss_timeout:
            self.reset()
        if not self.initialized:
            self._start(t, z)
            self.last_time = self.last_accepted = t
            return Update(True, np.zeros(2), 0.0)
        update = self._update(t, z)
        self.last_time = t
        if update.accepted:
            self.last_accepted = t
            self.consecutive_rejections = 0
            return update
        self.rejected += 1
        self.consecutive_rejections += 1
        if self.consecutive_rejections >= self.settings.max_rejections:
            self.reset()
            self._start(t, z)
            self.last_time = self.last_accepted = t
        return update

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (2,) and velocity (2,) at time ``t`` (not before the last measurement)."""
        if not self.initialized:
            raise IbvsInputError("no measurement yet")
        return self._predict(max(t, self.last_time))

    def position_std(self) -> float:
        """Standard deviation (m) of the estimated position, per axis, after the last update."""
        if not self.initialized:
            raise IbvsInputError("no measurement yet")
        return float(np.sqrt(max(self._position_variance(), 0.0)))


class NoPrediction(_Base):
    """The last measurement, standing still (the ``none`` estimator)."""

    def _reset(self) -> None:
        self._position = None

    def _start(self, t: float, z: np.ndarray) -> None:
        self._position = z

    def _update(self, t: float, z: np.ndarray) -> Update:
        innovation = z - self._position
        self._position = z
        return Update(True, innovation, 0.0)

    def _predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self._position.copy(), np.zeros(2)

    def _position_variance(self) -> float:
        return 0.5 * float(np.trace(self._r))


@lru_cache(maxsize=256)
def integrator_chain(order: int, dt: float, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` and ``Q`` of a chain of ``order`` integrators per axis over ``dt``, state ``(x, y, vx, vy, ...)``,
    white noise of ``variance`` on the last (filterpy's ``Q_discrete_white_noise``). Cached (read-only
    arrays): the frame period repeats, and building them was most of a CA update's time."""
    size = 2 * order
    f = np.eye(size)
    for k in range(1, order):
        f[np.arange(size - 2 * k), np.arange(2 * k, size)] = dt ** k / np.prod(np.arange(1, k + 1))
    axis = Q_discrete_white_noise(dim=order, dt=max(dt, 1e-6), var=variance)
    q = np.zeros((size, size))
    for offset in (0, 1):
        index = np.arange(offset, size, 2)
        q[np.ix_(index, index)] = axis
    f.flags.writeable = q.flags.writeable = False
    return f, q


class ConstantVelocityKalman(_Base):
    """Linear Kalman filter, state ``(x, y, vx, vy)``, white-noise acceleration."""

    order = 2
    filter_class: type[KalmanFilter] = KalmanFilter

    def _reset(self) -> None:
        self._filter = None

    def _start(self, t: float, z: np.ndarray) -> None:
        size = 2 * self.order
        kf = self.filter_class(dim_x=size, dim_z=2)
        kf.x = np.zeros((size, 1))
        kf.x[:2, 0] = z
        kf.H = np.eye(2, size)
        kf.P = np.diag([0.0] * 2 + [0.05 ** 2] * 2 + [0.1 ** 2] * (size - 4))
        kf.P[:2, :2] = self._r
        self._filter = kf

    def _noise_variance(self) -> float:
        return self.settings.acceleration_std ** 2

    def _transition(self, dt: float, variance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State ``(x, y, vx, vy[, ax, ay])``: each axis a chain of integrators, white noise (``variance``, by
        default the model's) on the last."""
        return integrator_chain(self.order, round(dt, 9), self._noise_variance() if variance is None else variance)

    def _update(self, t: float, z: np.ndarray) -> Update:
        self._predict_filter(t - self.last_time)
        filter_ = self._filter
        h = np.eye(2, 2 * self.order)
        innovation = z.reshape(2, 1) - h @ filter_.x
        nis = (innovation.T @ np.linalg.solve(h @ filter_.P @ h.T + self._r, innovation)).item()
        if nis > self.settings.gate:
            return Update(False, innovation.ravel(), nis)
        self._set_measurement_noise()
        filter_.update(z.reshape(2, 1))
        return Update(True, innovation.ravel(), nis)

    def _set_measurement_noise(self) -> None:
        self._filter.R = self._r

    def _predict_filter(self, dt: float) -> None:
        """The filter's predict step over ``dt``, before a measurement is gated and folded in."""
        self._filter.F, self._filter.Q = self._transition(dt)
        self._filter.predict()

    def _predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        f, _ = self._transition(t - self.last_time)
        state = (f @ self._filter.x).ravel()
        return state[:2], state[2:4]

    def _position_variance(self) -> float:
        return 0.5 * float(np.trace(self._filter.P[:2, :2]))


class ConstantAccelerationKalman(ConstantVelocityKalman):
    """Linear Kalman filter, state ``(x, y, vx, vy, ax, ay)``, white-noise jerk (``jerk_std``): it follows arcs,
    figure-eights and speed changes that a constant-velocity model lags. Its acceleration is fed forward: the
    position and velocity predicted at the actuation time include it (``v + a h``, ``p + v h + a h^2 / 2``)."""

    order = 3

    def _noise_variance(self) -> float:
        return self.settings.jerk_std ** 2


@lru_cache(maxsize=256)
def ornstein_uhlenbeck_velocity(dt: float, correlation_time: float, velocity_variance: float
                                ) -> tuple[np.ndarray, np.ndarray]:
    """``F`` and ``Q`` over ``dt`` of a position whose velocity is an Ornstein-Uhlenbeck process per axis,
    ``dv = -v / tau dt + sqrt(2 sigma^2 / tau) dW`` (stationary variance ``sigma^2``), state
    ``(x, y, vx, vy)``, discretized exactly: with ``a = exp(-dt / tau)``, ``x' = x + tau (1 - a) v``,
    ``v' = a v``, ``Q_vv = sigma^2 (1 - a^2)``, ``Q_xv = sigma^2 tau (1 - a)^2``,
    ``Q_xx = 2 sigma^2 tau (dt - 2 tau (1 - a) + tau (1 - a^2) / 2)`` (its series in ``dt / tau`` where
    the closed form cancels). Cached (read-only arrays)."""
    tau, variance, x = correlation_time, velocity_variance, dt / correlation_time
    decayed, decayed_twice = -np.expm1(-x), -np.expm1(-2.0 * x)
    bracket = x ** 3 / 3.0 - x ** 4 / 4.0 + 7.0 * x ** 5 / 60.0 if x < 1e-3 else x - 2.0 * decayed + 0.5 * decayed_twice
    axis_f = np.array([[1.0, tau * decayed], [0.0, 1.0 - decayed]])
    q_xv = variance * tau * decayed ** 2
    axis_q = np.array([[2.0 * variance * tau ** 2 * bracket, q_xv], [q_xv, variance * decayed_twice]])
    f, q = np.zeros((4, 4)), np.zeros((4, 4))
    for offset in (0, 1):
        index = np.array([offset, offset + 2])
        f[np.ix_(index, index)] = axis_f
        q[np.ix_(index, index)] = axis_q
    f.flags.writeable = q.flags.writeable = False
    return f, q


class OrnsteinUhlenbeckKalman(ConstantVelocityKalman):
    """Linear Kalman filter, state ``(x, y, vx, vy)``, the velocity an Ornstein-Uhlenbeck process that forgets
    itself in ``velocity_correlation_time`` (the velocity analogue of Singer's manoeuvre model): for a part
    that wanders (shaken on a feeder, pushed about), whose velocity a constant-velocity model would extrapolate
    far past its correlation time. Predicted ``h`` ahead, the part moves ``tau (1 - exp(-h / tau)) v`` (at most
    ``tau v``) and the predicted velocity decays; for ``h << tau`` it is the constant-velocity model."""

    def _transition(self, dt: float, variance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State ``(x, y, vx, vy)`` over ``dt``, exactly discretized (``ornstein_uhlenbeck_velocity``)."""
        return ornstein_uhlenbeck_velocity(round(dt, 9), self.settings.velocity_correlation_time,
                                           self.settings.velocity_std ** 2 if variance is None else variance)


class _ClosedFormLikelihoodKalman(KalmanFilter):
    """filterpy's ``KalmanFilter`` with the log-likelihood of its last innovation in closed form: scipy's general
    multivariate normal, which filterpy calls, was half the time of an IMM update."""

    @property
    def log_likelihood(self) -> float:
        if self._log_likelihood is None:
            innovation, covariance = self.y.ravel(), self.S
            self._log_likelihood = -0.5 * float(innovation @ np.linalg.solve(covariance, innovation)
                                                + np.linalg.slogdet(2.0 * np.pi * covariance)[1])
        return self._log_likelihood


@lru_cache(maxsize=256)
def velocity_jump_transition(dt: float, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` and ``Q`` of a constant-velocity model (white-noise acceleration of ``variance``) over ``dt`` in the
    constant-acceleration state ``(x, y, vx, vy, ax, ay)``: the acceleration is dropped (not carried on), so the
    model's prediction is that of a CV filter. Cached (read-only arrays)."""
    f_cv, q_cv = integrator_chain(2, dt, variance)
    f, q = np.zeros((6, 6)), np.zeros((6, 6))
    f[:4, :4], q[:4, :4] = f_cv, q_cv
    f.flags.writeable = q.flags.writeable = False
    return f, q


class InteractingMultipleModel(ConstantAccelerationKalman):
    """IMM (filterpy's ``IMMEstimator``) of three Kalman filters on the constant-acceleration state: a smooth CA
    model (white jerk ``jerk_std``), a manoeuvre CA model (``manoeuvre_jerk_std``) and a velocity-jump model, a
    constant-velocity filter of white acceleration ``jump_acceleration_std`` that drops the acceleration. The
    chance of leaving a model per update is ``mode_switch_probability``, split evenly between the other two.
    On a steady arc the smooth model dominates and filters the noise as the CA filter does; on a tight curve
    or a speed change the manoeuvre model takes over, where the CA filter lags (and its gate rejects the
    measurements it lags behind); at a reversal or a sudden stop the jump model has the new velocity two frames
    after it, where the CA filter and the EKF reject three frames as outliers, then restart from rest.
    The estimate is the mixture's; the gate uses the mixture's predicted state and covariance."""

    filter_class = _ClosedFormLikelihoodKalman
    MODELS = 3

    def _start(self, t: float, z: np.ndarray) -> None:
        filters = []
        for _ in range(self.MODELS):
            super()._start(t, z)
            filters.append(self._filter)
        stay = 1.0 - self.settings.mode_switch_probability
        switches = np.full((self.MODELS, self.MODELS), self.settings.mode_switch_probability / (self.MODELS - 1))
        np.fill_diagonal(switches, stay)
        self._filter = IMMEstimator(filters, np.full(self.MODELS, 1.0 / self.MODELS), switches)

    def _set_measurement_noise(self) -> None:
        for model in self._filter.filters:
            model.R = self._r

    def _predict_filter(self, dt: float) -> None:
        smooth, manoeuvre, jump = self._filter.filters
        smooth.F, smooth.Q = self._transition(dt, self.settings.jerk_std ** 2)
        manoeuvre.F, manoeuvre.Q = self._transition(dt, self.settings.manoeuvre_jerk_std ** 2)
        jump.F, jump.Q = velocity_jump_transition(round(dt, 9), self.settings.jump_acceleration_std ** 2)
        self._filter.predict()

    @property
    def mode_probabilities(self) -> np.ndarray:
        """Probabilities of the smooth, the manoeuvre and the velocity-jump model after the last update."""
        if not self.initialized:
            raise IbvsInputError("no measurement yet")
        return self._filter.mu.copy()


def ctrv_step(state: np.ndarray, dt: float) -> np.ndarray:
    """Constant turn rate and velocity motion (the paper's Eq. 36, integrated exactly).

    ``state = (x, y, heading, speed, turn_rate)``; for a turn rate ~0 the second-order expansion in the
    turn rate (the form of the paper's Eq. 35), which joins the exact arc smoothly.
    """
    x, y, heading, speed, turn = state
    if abs(turn) < 1e-6:
        c, s = np.cos(heading), np.sin(heading)
        return np.array([x + speed * dt * c - 0.5 * speed * dt * dt * turn * s,
                         y + speed * dt * s + 0.5 * speed * dt * dt * turn * c, heading + turn * dt, speed, turn])
    new_heading = heading + turn * dt
    return np.array([x + speed / turn * (np.sin(new_heading) - np.sin(heading)),
                     y + speed / turn * (np.cos(heading) - np.cos(new_heading)), new_heading, speed, turn])


def ctrv_jacobian(state: np.ndarray, dt: float) -> np.ndarray:
    """``d ctrv_step / d state`` (5x5): the EKF's F (Eq. 35, 37), derived for the exact integration."""
    _, _, heading, speed, turn = state
    jac = np.eye(5)
    if abs(turn) < 1e-6:
        c, s = np.cos(heading), np.sin(heading)
        jac[0, 2] = -speed * dt * s - 0.5 * speed * dt * dt * turn * c
        jac[0, 3] = dt * c - 0.5 * dt * dt * turn * s
        jac[0, 4] = -0.5 * speed * dt * dt * s
        jac[1, 2] = speed * dt * c - 0.5 * speed * dt * dt * turn * s
        jac[1, 3] = dt * s + 0.5 * dt * dt * turn * c
        jac[1, 4] = 0.5 * speed * dt * dt * c
    else:
        h1 = heading + turn * dt
        s0, c0, s1, c1 = np.sin(heading), np.cos(heading), np.sin(h1), np.cos(h1)
        jac[0, 2] = speed / turn * (c1 - c0)
        jac[0, 3] = (s1 - s0) / turn
        jac[0, 4] = speed * dt * c1 / turn - speed * (s1 - s0) / turn ** 2
        jac[1, 2] = speed / turn * (s1 - s0)
        jac[1, 3] = (c0 - c1) / turn
        jac[1, 4] = speed * dt * s1 / turn - speed * (c0 - c1) / turn ** 2
    jac[2, 4] = dt
    return jac


class _CtrvFilter(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear CTRV prediction (its own ``predict`` is linear)."""

    def __init__(self) -> None:
        super().__init__(dim_x=5, dim_z=2)
        self.dt = 0.0

    def predict_x(self, u=0) -> None:
        self.F = ctrv_jacobian(self.x.ravel(), self.dt)
        self.x = ctrv_step(self.x.ravel(), self.dt).reshape(5, 1)


def _hx(x: np.ndarray) -> np.ndarray:
    return x[:2]


def _h_jacobian(x: np.ndarray) -> np.ndarray:
    return np.array([[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0]])


class CtrvExtendedKalman(_Base):
    """Extended Kalman filter on the paper's model (Eq. 35-39): position, heading, speed, turn rate."""

    def _reset(self) -> None:
        self._filter = None
        self._first = None

    def _start(self, t: float, z: np.ndarray) -> None:
        self._first = (t, z)
        self._filter = None

    def _initialise(self, t: float, z: np.ndarray) -> None:
        t0, z0 = self._first
        delta = z - z0
        dt = max(t - t0, 1e-6)
        ekf = _CtrvFilter()
        ekf.x = np.array([[z[0]], [z[1]], [np.arctan2(delta[1], delta[0])], [np.linalg.norm(delta) / dt], [0.0]])
        ekf.P = np.diag([0.0, 0.0, 1.0, 0.05 ** 2, 0.5 ** 2])
        ekf.P[:2, :2] = self._r
        self._filter = ekf

    def _process_noise(self, dt: float) -> np.ndarray:
        heading = float(self._filter.x[2, 0])
        g = np.array([[0.5 * dt * dt * np.cos(heading), 0.0], [0.5 * dt * dt * np.sin(heading), 0.0],
                      [0.0, 0.5 * dt * dt], [dt, 0.0], [0.0, dt]])
        return g @ np.diag([self.settings.acceleration_std ** 2, self.settings.turn_acceleration_std ** 2]) @ g.T

    def _update(self, t: float, z: np.ndarray) -> Update:
        if self._filter is None:
            self._initialise(t, z)
            return Update(True, np.zeros(2), 0.0)
        ekf = self._filter
        ekf.dt = t - self.last_time
        ekf.Q = self._process_noise(ekf.dt)
        ekf.predict()
        ekf.R = self._r
        innovation = z.reshape(2, 1) - _hx(ekf.x)
        s = _h_jacobian(ekf.x) @ ekf.P @ _h_jacobian(ekf.x).T + ekf.R
        nis = (innovation.T @ np.linalg.solve(s, innovation)).item()
        if nis > self.settings.gate:
            return Update(False, innovation.ravel(), nis)
        ekf.update(z.reshape(2, 1), _h_jacobian, _hx)
        return Update(True, innovation.ravel(), nis)

    def _predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self._filter is None:
            return self._first[1].copy(), np.zeros(2)
        state = ctrv_step(self._filter.x.ravel(), t - self.last_time)
        heading, speed = state[2], state[3]
        return state[:2], speed * np.array([np.cos(heading), np.sin(heading)])

    def _position_variance(self) -> float:
        if self._filter is None:
            return 0.5 * float(np.trace(self._r))
        return 0.5 * float(np.trace(self._filter.P[:2, :2]))


class RecursiveLeastSquares(_Base):
    """Exponentially weighted least squares of a local constant-velocity model ``p(t) = a + b (t - t0)``.

    One RLS per axis with forgetting factor ``forgetting`` per sample; the time origin ``t0`` follows the
    track so the regressor stays well conditioned.
    """

    def _reset(self) -> None:
        self._theta = self._p = None
        self._origin = 0.0
        self._residual_var = None

    def _start(self, t: float, z: np.ndarray) -> None:
        self._origin = t
        self._theta = np.array([[z[0], z[1]], [0.0, 0.0]])
        self._p = np.diag([1.0, 100.0])
        self._residual_var = 0.5 * float(np.trace(self._r))

    def _recentre(self, t: float) -> None:
        shift = t - self._origin
        transform = np.array([[1.0, shift], [0.0, 1.0]])
        self._theta = transform @ self._theta
        self._p = transform @ self._p @ transform.T
        self._origin = t

    def _update(self, t: float, z: np.ndarray) -> Update:
        self._recentre(self.last_time)
        phi = np.array([1.0, t - self._origin])
        innovation = z - phi @ self._theta
        nis = float(innovation @ innovation) / (self._residual_var * (1.0 + float(phi @ self._p @ phi)))
        if nis > self.settings.gate:
            return Update(False, innovation, nis)
        lam = self.settings.forgetting
        gain = self._p @ phi / (lam + float(phi @ self._p @ phi))
        self._theta = self._theta + np.outer(gain, innovation)
        self._p = (self._p - np.outer(gain, phi @ self._p)) / lam
        self._residual_var = 0.9 * self._residual_var + 0.1 * max(float(innovation @ innovation) / 2.0,
                                                                  0.5 * float(np.trace(self._r)))
        return Update(True, innovation, nis)

    def _predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        phi = np.array([1.0, t - self._origin])
        return phi @ self._theta, self._theta[1].copy()

    def _position_variance(self) -> float:
        phi = np.array([1.0, self.last_time - self._origin])
        return self._residual_var * float(phi @ self._p @ phi)


def make_estimator(name: str, settings: EstimatorSettings | None = None) -> _Base:
    """The estimator by name (one of ``ESTIMATORS``)."""
    classes = {"none": NoPrediction, "kf": ConstantVelocityKalman, "ekf": CtrvExtendedKalman,
               "rls": RecursiveLeastSquares, "ca": ConstantAccelerationKalman, "imm": InteractingMultipleModel,
               "ou": OrnsteinUhlenbeckKalman}
    if name not in classes:
        raise IbvsInputError(f"unknown estimator {name!r}; one of {ESTIMATORS}")
    estimator = classes[name](settings or EstimatorSettings())
    estimator._reset()
    return estimator
