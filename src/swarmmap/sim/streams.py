"""Counter-based random streams: each robot's draws of each step from a hash, not a sequence.

The value of draw ``slot`` of robot ``robot`` at step ``step`` is SplitMix64's output at index
c = (step, robot, slot) packed into 64 bits, under a 64-bit key the run's
``numpy.random.Generator`` draws once (:func:`stream_keys`). Any thread can compute any draw, in
any order, so the simulator's kernels draw inside their parallel loops and give the same numbers
at any thread count and any storage order of the robots. NumPy's generators fill arrays from
one sequence (the normal ziggurat consumes a varying number of its outputs), which must then be
drawn serially, and numba's own ``np.random`` is a per-thread sequence, so no library gives this:
the mixing function is written here (Steele, Lea and Flood, "Fast splittable pseudorandom number
generators", OOPSLA 2014; the finaliser of Java's ``SplittableRandom``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit, prange

from ..errors import ParameterError

if TYPE_CHECKING:
    from ..domains.domain import Domain
    from .config import LocalizationConfig, SwarmConfig

ROBOT_BITS, SLOT_BITS = 24, 14
STEP_BITS = 64 - ROBOT_BITS - SLOT_BITS
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TO_UNIT = 2.0 ** -53
_POLAR_TRIES = 32  # uniform pairs a normal pair may reject (each with probability 1 - pi/4)

# what one run may draw, under each key: beyond these, two draws would share a counter
MAX_ROBOTS = 2 ** ROBOT_BITS
MAX_STEPS = 2 ** STEP_BITS
MAX_UNIFORMS = 2 ** SLOT_BITS
MAX_NORMALS = 2 * (2 ** SLOT_BITS // (2 * _POLAR_TRIES))  # the pairs normal_pair fits in the slots


def stream_keys(rng: np.random.Generator, k: int) -> np.ndarray:
    """``k`` independent 64-bit keys (uint64), drawn from the run's generator once."""
    return rng.integers(0, 2 ** 64, size=k, dtype=np.uint64, endpoint=False)


@njit(cache=True, inline="always")
def uniform(key, step, robot, slot):
    """The draw in [0, 1) of (step, robot, slot) under ``key``: SplitMix64's ``mix`` of
    key + (c + 1) * golden, its top 53 bits scaled (53 bits: every double in [0, 1) on a grid of 2^-53)."""
    c = (np.uint64(step) << np.uint64(ROBOT_BITS + SLOT_BITS)) | (np.uint64(robot) << np.uint64(SLOT_BITS)) \
        | np.uint64(slot)
    z = key + (c + np.uint64(1)) * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * _TO_UNIT


@njit(cache=True)
def normal_pair(key, step, robot, p):
    """Standard normal pair ``p`` of (step, robot) by Marsaglia's polar method: uniform points of
    [-1, 1)^2 until one lies inside the unit disc, from slots 2 (32 p + a) and 2 (32 p + a) + 1 at
    try a. Unlike Box-Muller it needs no sine or cosine (three times slower here). After 32
    rejections (probability 0.2146^32, about 4e-22) the last point's Box-Muller pair is taken."""
    for a in range(_POLAR_TRIES):
        slot = 2 * (_POLAR_TRIES * p + a)
        u = 2.0 * uniform(key, step, robot, slot) - 1.0
        v = 2.0 * uniform(key, step, robot, slot + 1) - 1.0
        s = u * u + v * v
        if 0.0 < s < 1.0:
            f = math.sqrt(-2.0 * math.log(s) / s)
            return u * f, v * f
    rad = math.sqrt(-2.0 * math.log(1.0 - 0.5 * (u + 1.0)))
    return rad * math.cos(math.pi * (v + 1.0)), rad * math.sin(math.pi * (v + 1.0))


@njit(cache=True, parallel=True)
def fill_normals(key, step, robot, out):
    """out[i, j] = standard normal draw j of robot ``robot[i]`` at ``step``: draws 2p and 2p + 1
    are :func:`normal_pair` p (the second of an odd count unused)."""
    n, k = out.shape
    for i in prange(n):
        r_id = robot[i]
        for p in range(0, k, 2):
            a, b = normal_pair(key, step, r_id, p // 2)
            out[i, p] = a
            if p + 1 < k:
                out[i, p + 1] = b


SENSOR_NORMALS = {"odometry": 3, "odometry+boundary-fix": 5, "rssi": 0, "exact": 0}
"""Normal draws per robot and step of each localization model's sensors (beside W's two), where
they do not depend on the domain."""


def normals_per_robot(loc: LocalizationConfig, domain: Domain) -> int:
    """Normal draws per robot and step with a counter-based stream: W (2), then the sensors' noise
    (the RSSI model's velocity (2) and signal (one per transmitter); the exact model's error (2))."""
    extra = {"rssi": 2 + len(domain.transmitters), "exact": 2}.get(loc.model, SENSOR_NORMALS[loc.model])
    return 2 + extra


def check_counter_capacity(swarm: SwarmConfig, loc: LocalizationConfig, domain: Domain) -> None:
    """Refuse, naming the option, a run that would outgrow the counter stream's fields
    (:data:`MAX_ROBOTS` and the others)."""
    extra_normals = normals_per_robot(loc, domain) - len(domain.transmitters) if loc.model == "rssi" else 0
    for field, value, most in (
            ("swarm.robots", swarm.robots, MAX_ROBOTS),
            ("swarm.duration_s / swarm.dt_s", swarm.steps, MAX_STEPS),
            ("swarm.max_retries", swarm.max_retries, MAX_UNIFORMS - 2),
            ("the number of domain.transmitters", len(domain.transmitters) if loc.model == "rssi" else 0,
             MAX_NORMALS - extra_normals)):
        if value > most:
            raise ParameterError(field, value, f"at most {most} with swarm.random_stream = 'counter'")
