"""Linearised modes of the half-vehicle about its static equilibrium, and static deflections.

The modes come from the one vector field: its Jacobian `A = d f / d y` at the zero state
(the static equilibrium) on a flat road, by `jax.jacfwd`. Its position and velocity columns
give the stiffness and damping matrices `K = -M A_qq` and `C = -M A_qv` of the linearised
equations `M q'' + C q' + K q = 0`, `q = [x_b, theta, x_f, x_r]`, `M = diag(m_b, J, m_f,
m_r)`. The undamped problem `K phi = w**2 M phi` gives the mode shapes by which the modes are
named (bounce, pitch, front and rear wheel hop); the eigenvalues of `A` itself give each
mode's natural frequency `|lambda| / 2 pi` and damping ratio `-Re(lambda) / |lambda|`.

**Convention for asymmetric dampers.** A damper with `c_u != c_d` has no derivative at
zero velocity. It is linearised as the symmetric damper with the mean coefficient
`(c_u + c_d) / 2`, the one that dissipates the same energy over a cycle of harmonic motion
(each half cycle dissipates in proportion to its own coefficient). A degressive damper
`c v / (1 + d |v|)` has slope `c` at `v = 0`, so its linearisation is that of the linear
damper: for strongly degressive dampers (large `d`) the small-amplitude damping ratio is
far above the one felt at the velocities of a hump crossing. Travel stops do not touch at
ride height and unilateral tyres are compressed there, so neither enters the linearisation.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..road.street import Street
from .vector_field import ModelArgs, vector_field
from .vehicle import Vehicle

__all__ = ["Mode", "ModalAnalysis", "StaticDeflectionsMM", "linear_modes",
           "linear_matrices", "static_deflections", "MODE_NAMES"]

#: The four modes, in the order `linear_modes` returns them.
MODE_NAMES = ("bounce", "pitch", "front_hop", "rear_hop")

_POS = (0, 2, 4, 6)
_VEL = (1, 3, 5, 7)


class Mode(NamedTuple):
    """One linearised mode.

    Attributes:
        name: "bounce", "pitch", "front_hop" or "rear_hop".
        frequency_hz: natural frequency `|lambda| / 2 pi` of the damped system, Hz.
        damped_frequency_hz: `Im(lambda) / 2 pi`, Hz (0 for an overdamped mode).
        damping_ratio: `-Re(lambda) / |lambda|` (> 1: overdamped, from the pair of real
            eigenvalues `lambda_1 lambda_2 = w**2`, `lambda_1 + lambda_2 = -2 zeta w`).
        undamped_frequency_hz: frequency of the undamped mode (M, K only), Hz.
        shape: undamped mode shape `[x_b (m), theta (rad), x_f (m), x_r (m)]`, shape (4,),
            scaled so that its largest kinetic-energy component is positive and the shape
            has unit modal mass.
        node_m: for a body mode, the position of its node ahead of the centre of mass (m,
            where `x_b - x theta = 0`); NaN for a wheel hop.
    """

    name: str
    frequency_hz: float
    damped_frequency_hz: float
    damping_ratio: float
    undamped_frequency_hz: float
    shape: np.ndarray
    node_m: float


class ModalAnalysis(NamedTuple):
    """The modes and the linearised matrices they come from.

    Attributes:
        modes: the four `Mode`s, ordered as `MODE_NAMES`.
        eigenvalues: the 8 eigenvalues of the state Jacobian, 1/s.
        M, C, K: the linearised mass (kg, kg m^2), damping and stiffness matrices, (4, 4).
    """

    modes: tuple
    eigenvalues: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray

    def __getitem__(self, key):  # modal["bounce"] as well as modal[0]
        if isinstance(key, str):
            for mode in self.modes:
                if mode.name == key:
                    return mode
            raise KeyError(f"no mode {key!r}; the modes are {', '.join(MODE_NAMES)}")
        return tuple.__getitem__(self, key)


def _symmetrised(vehicle: Vehicle) -> Vehicle:
    mean = {}
    for d in ("f1", "r1", "f2", "r2"):
        c = 0.5 * (getattr(vehicle, f"c_{d}u") + getattr(vehicle, f"c_{d}d"))
        mean[f"c_{d}u"] = c
        mean[f"c_{d}d"] = c
    return dataclasses.replace(vehicle, **mean)


def linear_matrices(vehicle: Vehicle):
    """State Jacobian and `M, C, K` of the linearised half-vehicle (the convention above).

    Args:
        vehicle: the half-vehicle.

    Returns:
        `(A, M, C, K)`: the (8, 8) Jacobian of the vector field at the zero state on a flat
        road (dampers replaced by their mean coefficient), and the (4, 4) matrices in
        `q = [x_b, theta, x_f, x_r]`.
    """
    sym = _symmetrised(vehicle)
    flat = Street.seed(h=0.0, A=0.0)
    args = ModelArgs(vehicle=sym, road=flat, speed=jnp.asarray(10.0))
    y0 = jnp.zeros(8)
    rhs = vector_field(0.0, y0, args)
    scale = float(sym.g)
    if not np.all(np.abs(np.asarray(rhs)) < 1e-9 * max(scale, 1.0)):
        raise ValueError(
            f"the zero state is not an equilibrium of this vehicle (residual "
            f"{np.asarray(rhs)}); its static deflections are inconsistent"
        )
    A = np.asarray(jax.jacfwd(lambda y: vector_field(0.0, y, args))(y0))
    M = np.diag([float(sym.m_b), float(sym.J), float(sym.m_f), float(sym.m_r)])
    acc = A[np.ix_(_VEL, _POS)]
    dacc = A[np.ix_(_VEL, _VEL)]
    K = -M @ acc
    C = -M @ dacc
    return A, M, C, K


def _mac(phi, q, M):
    # Modal assurance criterion, mass-weighted: 1 for parallel shapes.
    num = np.abs(phi @ M @ q) ** 2
    den = (phi @ M @ phi) * np.real(np.conj(q) @ M @ q)
    return float(num / den)


def linear_modes(vehicle: Vehicle) -> ModalAnalysis:
    """Linearised modes of the half-vehicle about its static equilibrium.

    Bounce and pitch are the two body modes (the one with the larger share of its kinetic
    energy in heave is bounce); front and rear hop the modes dominated by each wheel.
    Asymmetric dampers are linearised with their mean coefficient (module docstring).

    Args:
        vehicle: the half-vehicle (not batched).

    Returns:
        `ModalAnalysis`; `result["bounce"].frequency_hz` etc.

    Example:
        >>> import jaxhump
        >>> from jaxhump import vehicles
        >>> modes = vehicles.linear_modes(jaxhump.Vehicle())
        >>> round(modes["bounce"].frequency_hz, 2), round(modes["bounce"].damping_ratio, 3)
        (0.63, 0.011)
    """
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a jaxhump.Vehicle, got {type(vehicle).__name__}")
    if np.ndim(vehicle.m_b) != 0:
        raise ValueError("linear_modes takes one vehicle, not a batch; loop or vmap over it")
    A, M, C, K = linear_matrices(vehicle)
    m_half = np.sqrt(np.diag(M))
    w2, z = np.linalg.eigh(K / np.outer(m_half, m_half))
    phis = z / m_half[:, None]  # unit modal mass
    energy = (phis**2) * np.diag(M)[:, None]  # kinetic-energy share per coordinate
    dominant = np.argmax(np.stack([energy[0] + energy[1], energy[2], energy[3]]), axis=0)
    body = [j for j in range(4) if dominant[j] == 0]
    fronts = [j for j in range(4) if dominant[j] == 1]
    rears = [j for j in range(4) if dominant[j] == 2]
    if len(body) != 2 or len(fronts) != 1 or len(rears) != 1:
        # Strongly coupled: name by frequency, body modes the two lowest.
        order = list(np.argsort(w2))
        body, rest = order[:2], order[2:]
        fronts, rears = ([rest[0]], [rest[1]]) if energy[2, rest[0]] >= energy[3, rest[0]] \
            else ([rest[1]], [rest[0]])
    heave_share = [energy[0, j] / (energy[0, j] + energy[1, j]) for j in body]
    bounce, pitch = (body[0], body[1]) if heave_share[0] >= heave_share[1] else (body[1], body[0])
    undamped = {"bounce": bounce, "pitch": pitch, "front_hop": fronts[0], "rear_hop": rears[0]}

    lam, vec = np.linalg.eig(A)
    q = vec[list(_POS), :]
    complex_idx = [i for i in range(8) if lam[i].imag > 1e-9 * abs(lam[i])]
    real_idx = [i for i in range(8) if abs(lam[i].imag) <= 1e-9 * abs(lam[i])]
    # Greedy assignment of the oscillatory eigenpairs to the undamped modes by shape.
    pairs = sorted(((_mac(phis[:, j], q[:, i], M), name, i) for name, j in undamped.items()
                    for i in complex_idx), reverse=True)
    chosen: dict[str, int] = {}
    used = set()
    for _, name, i in pairs:
        if name in chosen or i in used:
            continue
        chosen[name] = i
        used.add(i)
    # Overdamped modes: each is a pair of real eigenvalues. Pair them and assign the pairs
    # to the remaining modes so that the shapes match best in total.
    over = [name for name in MODE_NAMES if name not in chosen]
    real_pairs: dict[str, tuple[int, int]] = {}
    if over:
        best, best_score = None, -1.0
        for perm in itertools.permutations(real_idx, 2 * len(over)):
            score = 0.0
            for n, name in enumerate(over):
                phi = phis[:, undamped[name]]
                score += _mac(phi, q[:, perm[2 * n]], M) + _mac(phi, q[:, perm[2 * n + 1]], M)
            if score > best_score:
                best, best_score = perm, score
        for n, name in enumerate(over):
            real_pairs[name] = (best[2 * n], best[2 * n + 1])
    modes = []
    for name in MODE_NAMES:
        j = undamped[name]
        phi = phis[:, j].copy()
        k = int(np.argmax(energy[:, j]))
        phi = phi if phi[k] >= 0 else -phi
        f0 = float(np.sqrt(max(w2[j], 0.0)) / (2 * np.pi))
        if name in chosen:
            li = lam[chosen[name]]
            wn = abs(li)
            zeta = float(-li.real / wn)
            fd = float(li.imag / (2 * np.pi))
        else:
            l1, l2 = (lam[i].real for i in real_pairs[name])
            wn = float(np.sqrt(l1 * l2))
            zeta = float(-(l1 + l2) / (2 * wn))
            fd = 0.0
        node = float(phi[0] / phi[1]) if name in ("bounce", "pitch") else float("nan")
        modes.append(Mode(name, float(wn / (2 * np.pi)), fd, zeta, f0, phi, node))
    return ModalAnalysis(tuple(modes), lam, M, C, K)


class StaticDeflectionsMM(NamedTuple):
    """Static deflections at ride height, mm.

    Attributes:
        tyre_front, tyre_rear: tyre compression under the static load, mm.
        suspension_front, suspension_rear: suspension compression from the unloaded
            spring, mm.
        bump_travel_front, bump_travel_rear: free travel in compression from ride height to
            the bump stop, mm (NaN without travel stops).
        rebound_travel_front, rebound_travel_rear: free travel in extension from ride
            height to the rebound stop, mm (NaN without travel stops).
    """

    tyre_front: float
    tyre_rear: float
    suspension_front: float
    suspension_rear: float
    bump_travel_front: float
    bump_travel_rear: float
    rebound_travel_front: float
    rebound_travel_rear: float


def static_deflections(vehicle: Vehicle) -> StaticDeflectionsMM:
    """Static tyre and suspension deflections and the travel left to the stops, in mm.

    Example:
        >>> import jaxhump
        >>> from jaxhump import vehicles
        >>> round(vehicles.static_deflections(jaxhump.Vehicle()).tyre_front)
        566
    """
    ds = vehicle.static_deflections()
    mm = 1000.0
    nan = float("nan")
    if vehicle.travel_stops:
        bump = ((float(vehicle.bump_stop_f) - float(ds.f2)) * mm,
                (float(vehicle.bump_stop_r) - float(ds.r2)) * mm)
        reb = ((float(ds.f2) - float(vehicle.rebound_stop_f)) * mm,
               (float(ds.r2) - float(vehicle.rebound_stop_r)) * mm)
    else:
        bump = reb = (nan, nan)
    return StaticDeflectionsMM(float(ds.f1) * mm, float(ds.r1) * mm, float(ds.f2) * mm,
                               float(ds.r2) * mm, *bump, *reb)
