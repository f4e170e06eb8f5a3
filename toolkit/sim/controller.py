"""Cascaded velocity controller: velocity error -> desired acceleration -> tilt and
collective thrust -> body torques -> rotor thrusts.

It runs many times per agent step, so it is written in plain Python floats: on 3-vectors
that is several times faster than numpy, whose per-call overhead would dominate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toolkit.sim.drone import GRAVITY, DroneConfig
from toolkit.utils.errors import ConfigError


@dataclass(frozen=True)
class ControllerConfig:
    vel_gain: float = 2.2  # 1/s: velocity error -> acceleration
    vel_integral_gain: float = 0.1  # 1/s^2: removes steady errors (mass, drag, saturation)
    integral_limit: float = 2.0  # m/s^2, anti-windup bound on the integral term
    max_tilt_deg: float = 35.0
    max_climb_accel: float = 5.0  # m/s^2 above hover
    max_sink_accel: float = 5.0  # m/s^2 below hover
    attitude_freq: float = 16.0  # rad/s, roll/pitch loop natural frequency
    yaw_freq: float = 5.0  # rad/s
    damping: float = 0.8

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value > 0:
                raise ConfigError(f"ControllerConfig.{name} must be positive, got {value}")
        if not self.max_tilt_deg < 80:
            raise ConfigError(
                f"ControllerConfig.max_tilt_deg must be < 80, got {self.max_tilt_deg}"
            )
        if not self.max_sink_accel < GRAVITY:
            raise ConfigError(
                f"ControllerConfig.max_sink_accel must be < g, got {self.max_sink_accel}"
            )


class VelocityController:
    """Tracks a world-frame velocity command at a yaw set by `reset` or `set_yaw`.

    Call it with the free joint's qpos (7) and qvel (6) as float lists; it returns the four
    rotor thrusts in newtons, already clipped to the rotors' limits.
    """

    def __init__(
        self, drone: DroneConfig, cfg: ControllerConfig, dt: float, bound_yaw: bool = False
    ) -> None:
        self.drone, self.cfg, self.dt = drone, cfg, dt
        self.tan_tilt = math.tan(math.radians(cfg.max_tilt_deg))
        j = drone.inertia
        w = (cfg.attitude_freq, cfg.attitude_freq, cfg.yaw_freq)
        self.k_att = tuple(j[i] * w[i] ** 2 for i in range(3))
        self.k_rate = tuple(2 * cfg.damping * w[i] * j[i] for i in range(3))
        rotors = drone.rotors()
        alloc = np.array(
            [
                [1.0] * 4,
                [y for _, y, _ in rotors],
                [-x for x, _, _ in rotors],
                [s * drone.drag_coef for _, _, s in rotors],
            ]
        )
        self.mix = tuple(tuple(row) for row in np.linalg.inv(alloc).tolist())
        # With `bound_yaw`, yaw torque is bounded to 3/4 of what the rotors give at hover
        # without changing the collective, so a turn does not cost height. A held yaw goes
        # unbounded, as it always has, so its flights stay the same to the bit.
        turn = 0.75 * drone.mass * GRAVITY * drone.drag_coef
        self.max_yaw_torque = turn if bound_yaw else math.inf
        self.reset(0.0)

    def reset(self, yaw: float) -> None:
        self.set_yaw(yaw)
        self.ix = self.iy = self.iz = 0.0

    def set_yaw(self, yaw: float, rate: float = 0.0, accel: float = 0.0) -> None:
        """Hold `yaw` (rad), turning at `rate` (rad/s) and speeding up at `accel` (rad/s^2):
        both are fed forward, so a turn is tracked without the lag of a pure attitude loop."""
        self.yaw, self.yaw_rate, self.yaw_torque = yaw, rate, self.drone.inertia[2] * accel
        self.cos_yaw, self.sin_yaw = math.cos(yaw), math.sin(yaw)

    def desired_acceleration(self, v: list[float], cmd: tuple[float, float, float]):
        cfg = self.cfg
        ex, ey, ez = cmd[0] - v[0], cmd[1] - v[1], cmd[2] - v[2]
        kv, ki = cfg.vel_gain, cfg.vel_integral_gain
        ax, ay = kv * ex + ki * self.ix, kv * ey + ki * self.iy
        az = kv * ez + ki * self.iz
        azc = min(max(az, -cfg.max_sink_accel), cfg.max_climb_accel)
        # Tilt limit: the horizontal share of the thrust vector is bounded.
        h, hmax = math.hypot(ax, ay), (GRAVITY + azc) * self.tan_tilt
        # Conditional integration: no windup while a limit is active.
        lim, dt = cfg.integral_limit / ki, self.dt
        if h <= hmax:
            self.ix = min(max(self.ix + ex * dt, -lim), lim)
            self.iy = min(max(self.iy + ey * dt, -lim), lim)
        else:
            ax, ay = ax * hmax / h, ay * hmax / h
        if az == azc:
            self.iz = min(max(self.iz + ez * dt, -lim), lim)
        return ax, ay, azc

    def __call__(self, qpos: list[float], qvel: list[float], cmd: tuple[float, float, float]):
        ax, ay, az = self.desired_acceleration(qvel[0:3], cmd)
        m = self.drone.mass
        fx, fy, fz = m * ax, m * ay, m * (az + GRAVITY)
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        zx, zy, zz = fx / fn, fy / fn, fz / fn  # desired body z axis

        # Desired attitude: body z along the thrust, body x as close to the held yaw as it can.
        cx, cy = self.cos_yaw, self.sin_yaw
        yx, yy, yz = -zz * cy, zz * cx, zx * cy - zy * cx  # z_d x (cos, sin, 0)
        yn = math.sqrt(yx * yx + yy * yy + yz * yz)
        yx, yy, yz = yx / yn, yy / yn, yz / yn
        xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx

        # Current attitude from the quaternion (columns are body axes in the world).
        w, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
        r00, r01, r02 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)
        r10, r11, r12 = 2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)
        r20, r21, r22 = 2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)

        # Collective thrust: the desired force projected on the current body z axis.
        thrust = max(fx * r02 + fy * r12 + fz * r22, 0.0)

        # M = R_d^T R; attitude error e = vee(M - M^T) / 2 (Lee et al., 2010).
        m01 = xx * r01 + xy * r11 + xz * r21
        m02 = xx * r02 + xy * r12 + xz * r22
        m10 = yx * r00 + yy * r10 + yz * r20
        m12 = yx * r02 + yy * r12 + yz * r22
        m20 = zx * r00 + zy * r10 + zz * r20
        m21 = zx * r01 + zy * r11 + zz * r21
        ex, ey, ez = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)
        wx, wy, wz = qvel[3], qvel[4], qvel[5]  # body-frame angular velocity
        ka, kr = self.k_att, self.k_rate
        tx = -ka[0] * ex - kr[0] * wx
        ty = -ka[1] * ey - kr[1] * wy
        tz = self.yaw_torque - ka[2] * ez - kr[2] * (wz - self.yaw_rate)
        tz = min(max(tz, -self.max_yaw_torque), self.max_yaw_torque)

        fmax = self.drone.max_rotor_thrust
        return tuple(
            min(max(row[0] * thrust + row[1] * tx + row[2] * ty + row[3] * tz, 0.0), fmax)
            for row in self.mix
        )


TURN_MIN_SPEED = 0.3  # m/s: a slower horizontal command leaves the heading's aim where it is


class YawReference:
    """A heading that turns toward a target at a bounded rate and acceleration and brakes
    to stop on it: a profile the airframe's yaw loop follows without saturating its torque
    (a step or a ramp that starts at full rate would saturate it and overshoot)."""

    def __init__(self, max_rate: float, max_accel: float, dt: float) -> None:
        self.max_rate, self.max_accel, self.dt = max_rate, max_accel, dt
        self.reset(0.0)

    def reset(self, yaw: float) -> None:
        self.yaw = self.target = yaw
        self.rate = self.accel = 0.0

    def aim(self, cmd: tuple[float, float, float]) -> None:
        """Turn toward the command's horizontal direction; slower commands keep the aim."""
        if math.hypot(cmd[0], cmd[1]) >= TURN_MIN_SPEED:
            self.target = math.atan2(cmd[1], cmd[0])

    def step(self) -> None:
        """Advance one control tick."""
        a, dt = self.max_accel, self.dt
        gap = math.remainder(self.target - self.yaw, math.tau)
        # The fastest rate v that still stops within the gap: v dt + v^2 / 2a = |gap|.
        brake = a * (math.sqrt(dt * dt + 2 * abs(gap) / a) - dt)
        want = math.copysign(min(brake, self.max_rate, abs(gap) / dt), gap)
        rate = min(max(want, self.rate - a * dt), self.rate + a * dt)
        self.rate, self.accel = rate, (rate - self.rate) / dt
        self.yaw = math.remainder(self.yaw + rate * dt, math.tau)
