"""The virtual pendulum of eq. 1 in closed form: ``phi'' = -(g / l_p) sin(phi)``.

A swinging leg's angle is an exact function of time, so neither engine integrates it: the
analytic engine evaluates it at any instant (events, samples), the MuJoCo controller reads its
reference from it. With ``w^2 = g / l_p`` and ``kappa^2 = sin^2(phi/2) + phi'^2 / (4 w^2)``
(the energy, scaled so the separatrix is ``kappa = 1``):

- libration (kappa < 1): ``sin(phi/2) = kappa sn(u | kappa^2)``, ``phi' = 2 kappa w cn(u)``,
  ``cos(phi/2) = dn(u)``, with ``u = w (t - t0) + u0``;
- circulation (kappa > 1, the leg swings over the top): ``phi/2 = am(u | 1/kappa^2)``,
  ``phi' = 2 sigma kappa w dn(u)``, with ``u = sigma kappa w (t - t0) + u0``.

Jacobi's functions come from the arithmetic-geometric mean (Abramowitz & Stegun 16.4) and the
incomplete integral F from Carlson's R_F, both accurate to a few ulps. A motion is a small float
array (see ``M_*``) made by :func:`motion` and read by :func:`evaluate`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_AGM_TERMS = 16

# Layout of a motion array. M_AGM_N, M_AGM_A and the M_AGM_RATIO block keep the AGM sequence
# of the motion's parameter m (its last index n, a[n], and c[i] / a[i] for i = 0..n), which
# every evaluation would otherwise recompute: ellipj's descent from them is the same arithmetic.
M_T0, M_U0, M_RATE, M_PARAM, M_KAPPA, M_OMEGA, M_SIGMA, M_QUARTER, M_KIND, M_AGM_N, \
    M_AGM_A = range(11)
M_AGM_RATIO = 11
N_MOTION = M_AGM_RATIO + _AGM_TERMS
LIBRATION, CIRCULATION, REST = 0.0, 1.0, 2.0


@njit(cache=True)
def _agm(m: float, a: np.ndarray, c: np.ndarray) -> int:
    """AGM sequence for parameter m in [0, 1): fills a[n], c[n]; returns the last index."""
    a[0] = 1.0
    b = math.sqrt(1.0 - m)
    c[0] = math.sqrt(m)
    n = 0
    while abs(c[n]) > 1e-16 * a[n] and n < _AGM_TERMS - 1:
        a[n + 1] = 0.5 * (a[n] + b)
        c[n + 1] = 0.5 * (a[n] - b)
        b = math.sqrt(a[n] * b)
        n += 1
    return n


# Compiled code keeps the AGM scratch on the stack; NUMBA_DISABLE_JIT runs (pure Python, where no
# intrinsic runs) use arrays. A global constant, so the compiled functions keep one branch.
_STACK = not numba.config.DISABLE_JIT


@intrinsic
def _agm_scratch(typingctx):
    """A pointer to _AGM_TERMS floats on the calling function's stack (alloca in its entry
    block): the AGM sequence is only needed inside one call, and the two heap arrays it took
    cost a quarter of ellipj, which the engine's touchdown scan calls ~100 times a run."""
    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64),
                                   size=_AGM_TERMS)
    return types.CPointer(types.float64)(), codegen


@njit(cache=True)
def ellipk(m: float) -> float:
    """Complete elliptic integral of the first kind K(m), 0 <= m < 1."""
    if _STACK:
        a = numba.carray(_agm_scratch(), _AGM_TERMS)
        c = numba.carray(_agm_scratch(), _AGM_TERMS)
    else:
        a, c = np.empty(_AGM_TERMS), np.empty(_AGM_TERMS)
    n = _agm(m, a, c)
    return 0.5 * math.pi / a[n]


@njit(cache=True)
def ellipj(u: float, m: float) -> tuple[float, float, float, float]:
    """Jacobi elliptic functions (sn, cn, dn, am) of u for parameter m in [0, 1)."""
    if _STACK:
        a = numba.carray(_agm_scratch(), _AGM_TERMS)
        c = numba.carray(_agm_scratch(), _AGM_TERMS)
    else:
        a, c = np.empty(_AGM_TERMS), np.empty(_AGM_TERMS)
    n = _agm(m, a, c)
    for i in range(1, n + 1):
        c[i] = c[i] / a[i]
    return _descend(u, m, n, a[n], c, 0)


@njit(cache=True, _nrt=False)
def _descend(u: float, m: float, n: int, a_n: float, ratio: np.ndarray,
             at: int) -> tuple[float, float, float, float]:
    """ellipj from the AGM sequence of m: its last index n, a[n] and c[i] / a[i] in
    ``ratio[at + i]``."""
    quarter = 0.5 * math.pi / a_n
    # Reduce u to [-K, K]: am(u + 2K j) = am(u) + j pi, keeps the descent accurate for large u.
    j = math.floor(u / (2.0 * quarter) + 0.5)
    ur = u - 2.0 * j * quarter
    phi = (2.0**n) * a_n * ur
    for i in range(n, 0, -1):
        phi = 0.5 * (phi + math.asin(ratio[at + i] * math.sin(phi)))
    # phi = am(ur) in [-pi/2, pi/2]; dn = sqrt(1 - m sn^2) >= sqrt(1 - m) > 0.
    sn, cn = math.sin(phi), math.cos(phi)
    dn = math.sqrt(1.0 - m * sn * sn)
    sign = -1.0 if j % 2 != 0 else 1.0
    return sign * sn, sign * cn, dn, phi + j * math.pi


@njit(cache=True)
def _keep_agm(m: float, out: np.ndarray) -> None:
    """Store the AGM sequence of m in a motion array (M_AGM_*)."""
    if _STACK:
        a = numba.carray(_agm_scratch(), _AGM_TERMS)
        c = numba.carray(_agm_scratch(), _AGM_TERMS)
    else:
        a, c = np.empty(_AGM_TERMS), np.empty(_AGM_TERMS)
    n = _agm(m, a, c)
    out[M_AGM_N] = n
    out[M_AGM_A] = a[n]
    for i in range(1, n + 1):
        out[M_AGM_RATIO + i] = c[i] / a[i]


@njit(cache=True)
def carlson_rf(x: float, y: float, z: float) -> float:
    """Carlson's symmetric elliptic integral R_F(x, y, z) by duplication (x, y, z >= 0)."""
    for _ in range(60):
        sx, sy, sz = math.sqrt(x), math.sqrt(y), math.sqrt(z)
        lam = sx * sy + sy * sz + sz * sx
        x, y, z = 0.25 * (x + lam), 0.25 * (y + lam), 0.25 * (z + lam)
        mean = (x + y + z) / 3.0
        dx, dy, dz = 1.0 - x / mean, 1.0 - y / mean, 1.0 - z / mean
        if max(abs(dx), abs(dy), abs(dz)) < 1e-4:
            e2 = dx * dy - dz * dz
            e3 = dx * dy * dz
            return (1.0 - e2 / 10.0 + e3 / 14.0 + e2 * e2 / 24.0 - 3.0 * e2 * e3 / 44.0) \
                / math.sqrt(mean)
    return 1.0 / math.sqrt((x + y + z) / 3.0)


@njit(cache=True)
def ellipf(phi: float, m: float, quarter: float) -> float:
    """Incomplete elliptic integral F(phi | m) for any real phi (K(m) = ``quarter`` given)."""
    j = math.floor(phi / math.pi + 0.5)
    pr = phi - j * math.pi  # in [-pi/2, pi/2]
    s, c = math.sin(pr), math.cos(pr)
    return 2.0 * j * quarter + s * carlson_rf(c * c, 1.0 - m * s * s, 1.0)


@njit(cache=True)
def motion(phi: float, phidot: float, lp: float, g: float, t0: float) -> np.ndarray:
    """The exact pendulum motion through (phi, phi') (rad, rad/s) at time t0 (s), length lp (m)."""
    out = np.zeros(N_MOTION)
    omega = math.sqrt(g / lp)
    half = math.sin(0.5 * phi)
    kappa2 = half * half + phidot * phidot / (4.0 * omega * omega)
    out[M_T0] = t0
    out[M_OMEGA] = omega
    if kappa2 == 0.0:
        out[M_KIND] = REST  # hanging straight down and at rest: phi stays 0
        out[M_U0] = phi
        return out
    kappa = math.sqrt(kappa2)
    out[M_KAPPA] = kappa
    if kappa < 1.0:
        m = kappa2
        quarter = ellipk(m)
        # am(u0) from sn = sin(phi/2) / kappa, cn = phi' / (2 kappa w); cos(phi/2) = dn >= 0
        # holds for |phi| < pi, which a librating pendulum never leaves.
        am0 = math.atan2(half, phidot / (2.0 * omega))
        out[M_KIND] = LIBRATION
        out[M_RATE] = omega
        out[M_U0] = ellipf(am0, m, quarter)
    else:
        m = 1.0 / kappa2
        quarter = ellipk(m)
        sigma = 1.0 if phidot >= 0.0 else -1.0
        out[M_KIND] = CIRCULATION
        out[M_SIGMA] = sigma
        out[M_RATE] = sigma * kappa * omega
        out[M_U0] = ellipf(0.5 * phi, m, quarter)  # phi/2 = am(u0), unwrapped
    out[M_PARAM] = m
    out[M_QUARTER] = quarter
    _keep_agm(m, out)
    return out


@njit(cache=True, _nrt=False)
def evaluate(mo: np.ndarray, t: float) -> tuple[float, float]:
    """(phi, phi') of the motion ``mo`` at time t (s)."""
    return evaluate_at(mo, 0, t)


@njit(cache=True, _nrt=False)
def evaluate_at(arr: np.ndarray, at: int, t: float) -> tuple[float, float]:
    """:func:`evaluate` of the motion stored in ``arr`` from index ``at`` on (a swing segment
    holds one): read in place, as a slice would cost a reference count per evaluation."""
    if arr[at + M_KIND] == REST:
        return arr[at + M_U0], 0.0
    u = arr[at + M_U0] + arr[at + M_RATE] * (t - arr[at + M_T0])
    sn, cn, dn, am = _descend(u, arr[at + M_PARAM], int(arr[at + M_AGM_N]), arr[at + M_AGM_A],
                              arr, at + M_AGM_RATIO)
    kappa, omega = arr[at + M_KAPPA], arr[at + M_OMEGA]
    if arr[at + M_KIND] == LIBRATION:
        return 2.0 * math.atan2(kappa * sn, dn), 2.0 * kappa * omega * cn
    return 2.0 * am, 2.0 * arr[at + M_SIGMA] * kappa * omega * dn


@njit(cache=True, _nrt=False)
def max_rate(mo: np.ndarray, at: int = 0) -> float:
    """Largest |phi'| the motion (stored in ``mo`` from index ``at`` on) reaches, rad/s (at the
    bottom of the swing)."""
    return 2.0 * mo[at + M_KAPPA] * mo[at + M_OMEGA]
