"""What a driver feels crossing each hump of a street: peak, VDV, MTVV and a comfort label.

A hump is crossed in a few tenths of a second (a 3.7 m round-top at 20 km/h: 0.67 s under
each wheel, 1.1 s from the front wheel's arrival to the rear wheel's departure for a 2.5 m
wheelbase), and the body rings for about a second after. A long-window r.m.s. of such a
record mostly measures the length of the window. Per crossing, jaxhump therefore reports
(ISO 2631-1 section 6.3 for shocks):

- the peak vertical acceleration at the seat, unweighted, in m/s^2 and in g (what
  acceleration measurements over humps report), and its Wk-weighted peak;
- the Wk-weighted vibration dose value VDV over the crossing window (fourth power: it keeps
  the shock's weight whatever the window's length);
- the MTVV, the largest 1 s running r.m.s. of the weighted signal inside the window, and the
  ISO 2631-1 Annex C comfort label of that value (the standard's labels are for r.m.s.
  values; the MTVV is the r.m.s. of the worst second, the one a passenger remembers).

A crossing window runs from `before` seconds before the front wheel meets the hump (its
enveloped extent) to `after` seconds after the rear wheel leaves it, cut at the next hump's
arrival and the previous hump's departure so that windows never share a hump.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import KMH_TO_MS, SPEED_MAX_KMH, check_real
from ..numerics.simulate import SimulationResult
from ..road.abstract import AbstractRoad
from .comfort import seat_acceleration
from .iso2631 import comfort_label, iso2631_weighting, mtvv, vdv

__all__ = ["CrossingMetrics", "crossing_metrics", "crossing_windows", "peak_acceleration",
           "STANDARD_GRAVITY"]

#: Standard gravity, m/s^2 (for accelerations in g).
STANDARD_GRAVITY = 9.80665


def peak_acceleration(signal, *, where=None) -> Float[Array, "..."]:
    """Largest `|signal|` over the last axis, optionally inside a mask.

    Args:
        signal: acceleration, m/s^2, shape (..., n).
        where: optional mask of shape (n,) or (..., n): 1 (or True) inside the window.

    Returns:
        Peak, m/s^2, shape (...).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> float(jaxhump.peak_acceleration(jnp.array([0.1, -2.5, 1.0])))
        2.5
    """
    a = jnp.abs(jnp.asarray(signal, dtype=float))
    if where is not None:
        a = jnp.where(jnp.broadcast_to(jnp.asarray(where), a.shape) > 0, a, 0.0)
    return jnp.max(a, axis=-1)


def crossing_windows(street: AbstractRoad, speed_kmh, wheelbase, *, before: float = 0.5,
                     after: float = 1.5) -> Float[Array, "n 2"]:
    """Time windows (s) of each hump's crossing, shape `(n_humps, 2)`: start and end.

    Args:
        street: the street.
        speed_kmh: cruising speed, km/h (the one given to `simulate`).
        wheelbase: `l_f + l_r`, m.
        before: time before the front wheel meets the hump, s, >= 0.
        after: time after the rear wheel leaves it, s, >= 0.

    Returns:
        `[[t_start, t_end], ...]`, s.

    Example:
        >>> import jaxhump
        >>> st = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 2, 50.0, first_at=10.0)
        >>> w = jaxhump.crossing_windows(st, 36.0, 2.5, before=0.5, after=1.0)
        >>> [round(float(t), 2) for t in w[0]]                   # 10 m at 10 m/s, ...
        [0.5, 2.62]
    """
    check_real("speed_kmh", speed_kmh, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")
    check_real("before", before, lo=0.0, unit="s")
    check_real("after", after, lo=0.0, unit="s")
    if not isinstance(street, AbstractRoad):
        raise TypeError(f"street must be a road (jaxhump.Street), got {type(street).__name__}")
    v = jnp.asarray(speed_kmh, dtype=float) * KMH_TO_MS
    arrive, leave = street.hump_crossings(v, wheelbase)
    start = arrive - before
    end = leave + after
    start = start.at[1:].set(jnp.maximum(start[1:], leave[:-1]))
    end = end.at[:-1].set(jnp.minimum(end[:-1], arrive[1:]))
    return jnp.stack([start, end], axis=-1)


class CrossingMetrics(eqx.Module):
    """Per-hump crossing metrics of one trajectory (arrays of shape `(n_humps,)`).

    Attributes:
        t_start, t_end: crossing windows, s.
        peak_acc: peak unweighted vertical acceleration at the seat, m/s^2.
        peak_g: the same in g (9.80665 m/s^2).
        peak_weighted: peak of the Wk-weighted acceleration, m/s^2.
        vdv: Wk-weighted vibration dose value over the window, m/s^1.75.
        mtvv: largest Wk-weighted 1 s running r.m.s. in the window, m/s^2.
        labels: ISO 2631-1 Annex C comfort label of each MTVV (static).
    """

    t_start: Float[Array, " n"]
    t_end: Float[Array, " n"]
    peak_acc: Float[Array, " n"]
    peak_g: Float[Array, " n"]
    peak_weighted: Float[Array, " n"]
    vdv: Float[Array, " n"]
    mtvv: Float[Array, " n"]
    labels: tuple = eqx.field(static=True)

    def rows(self) -> list[dict]:
        """One dict per hump (plain floats and the label), e.g. for a table or JSON."""
        out = []
        for i, label in enumerate(self.labels):
            out.append({
                "hump": i, "t_start_s": float(self.t_start[i]), "t_end_s": float(self.t_end[i]),
                "peak_acc_ms2": float(self.peak_acc[i]), "peak_g": float(self.peak_g[i]),
                "peak_weighted_ms2": float(self.peak_weighted[i]),
                "vdv_ms175": float(self.vdv[i]), "mtvv_ms2": float(self.mtvv[i]),
                "label": label,
            })
        return out


def crossing_metrics(result: SimulationResult, vehicle, street: AbstractRoad, x_seat=0.0, *,
                     before: float = 0.5, after: float = 1.5,
                     weighting: str | None = "Wk") -> CrossingMetrics:
    """Peak, VDV, MTVV and comfort label at the seat for every hump of a street.

    The weighting runs over the whole record (the filter's history counts), then each
    crossing window picks its samples.

    Args:
        result: a `SimulationResult` over `street`, evenly sampled, long enough to hold the
            windows (windows are cut at the record's ends).
        vehicle: the `Vehicle` that was simulated (its wheelbase places the rear wheel).
        street: the `Street` that was driven.
        x_seat: seat position ahead of the centre of mass, m (see `seat_acceleration`).
        before, after: window margins, s (see `crossing_windows`).
        weighting: ISO 2631-1 weighting of VDV, MTVV and the weighted peak ("Wk",
            default), or None for the raw acceleration.

    Returns:
        `CrossingMetrics`.

    Raises:
        ValueError: uneven sampling, or a window that holds no sample.

    Example:
        >>> import jaxhump
        >>> car, st = jaxhump.Vehicle(), jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 1, 5.0)
        >>> res = jaxhump.simulate(car, st, 20.0, 8.0)                   # doctest: +SKIP
        >>> jaxhump.crossing_metrics(res, car, st, 0.3).rows()[0]["label"]  # doctest: +SKIP
    """
    ts = np.asarray(result.ts)
    steps = np.diff(ts)
    if ts.shape[0] < 2 or not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
        raise ValueError("result.ts must be evenly spaced (the default save times are)")
    dt = float(steps[0])
    windows = crossing_windows(street, result.speed_kmh, vehicle.wheelbase, before=before,
                               after=after)
    a = seat_acceleration(result, x_seat)
    a_w = a if weighting is None else iso2631_weighting(a, dt, weighting)
    t = jnp.asarray(ts)
    masks = (t[None, :] >= windows[:, :1]) & (t[None, :] <= windows[:, 1:])
    empty = ~np.asarray(jnp.any(masks, axis=-1))
    if np.any(empty):
        i = int(np.argmax(empty))
        raise ValueError(
            f"the crossing window of hump {i} ({float(windows[i, 0]):g}-"
            f"{float(windows[i, 1]):g} s) holds no sample of the record "
            f"({ts[0]:g}-{ts[-1]:g} s): simulate longer"
        )
    m = masks.astype(float)
    a, a_w = jnp.broadcast_to(a, m.shape), jnp.broadcast_to(a_w, m.shape)
    peak = peak_acceleration(a, where=m)
    m_vdv = vdv(a_w, dt, weighting=None, where=m)
    m_mtvv = mtvv(a_w, dt, weighting=None, where=m)
    labels = tuple(comfort_label(float(x)) for x in np.asarray(m_mtvv))
    return CrossingMetrics(
        t_start=windows[:, 0], t_end=windows[:, 1], peak_acc=peak,
        peak_g=peak / STANDARD_GRAVITY, peak_weighted=peak_acceleration(a_w, where=m),
        vdv=m_vdv, mtvv=m_mtvv, labels=labels,
    )
