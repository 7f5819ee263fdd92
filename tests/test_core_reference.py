"""`jaxhump.simulate` against an independent SciPy reference of the seed's model.

The reference below is written from the paper (eqs. 1-14) and SPEC.md alone, in plain
Python floats, and shares no code with jaxhump. It is integrated with SciPy's DOP853 at
rtol 1e-11 / atol 1e-13, piecewise between the trapezoid's corner times, so that every
step of the reference sees a smooth right-hand side and its own error is far below the
1e-6 m / 1e-6 rad asked of jaxhump.
"""

from __future__ import annotations

import math

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from scipy.integrate import solve_ivp

import jaxhump

T_END = 2.0
TS = np.linspace(0.0, T_END, 201)
MAX_HUMPS = 128  # fixed, so that every call shares one compiled solve
TOL_X = 1e-6  # m
TOL_THETA = 1e-6  # rad

TABLE1 = dict(
    m_b=1180.0, m_f=50.0, m_r=45.0, J=633.615, g=9.81, l_f=1.123, l_r=1.377,
    k_f1=14000.0, k_r1=14000.0, k_f2=36952.0, k_r2=30130.0,
    n_f1=1.25, n_r1=1.25, n_f2=1.5, n_r2=1.5,
    c_f1u=10.0, c_f1d=10.0, c_r1u=10.0, c_r1d=10.0,
    c_f2u=500.0, c_f2d=359.7, c_r2u=500.0, c_r2d=359.7,
)


# ---------------------------------------------------------------- the reference model
class RefRoad:
    """Eqs. 1-5 in road position p = v (t - t_on), duty ratio delta = s1 / s."""

    def __init__(self, h, s1, s2, A, sigma, t_on, n_humps):
        self.h, self.s1, self.s2, self.A, self.sigma = h, s1, s2, A, sigma
        self.t_on, self.n = t_on, n_humps
        self.s = s1 + s2

    def z(self, p):
        """Height (m) and slope dz/dp at road position p (m)."""
        if p < 0.0 or p >= self.n * self.s:
            return 0.0, 0.0
        k = math.floor(p / self.s)
        u = p - k * self.s
        ta = self.s1 / 4.0  # eq. 2 with T1 = delta T, ta = T1/4, tb = T1 - T1/4, in space
        tb = self.s1 - ta
        if u <= ta:
            trap, dtrap = self.h / ta * u, self.h / ta
        elif u <= tb:
            trap, dtrap = self.h, 0.0
        elif u <= self.s1:
            trap, dtrap = self.h / (self.s1 - tb) * (self.s1 - u), -self.h / (self.s1 - tb)
        else:
            trap, dtrap = 0.0, 0.0
        w = 2.0 * math.pi * self.sigma / self.s  # f2 = sigma f1, f1 = v / s (eqs. 3-4)
        return trap + self.A * math.sin(w * p), dtrap + self.A * w * math.cos(w * p)

    def corners(self, L, speed, rear_lead, t_end):
        """All times in (0, t_end) where either wheel's input has a kink."""
        ps = [0.0, self.n * self.s]
        for k in range(int(self.n) + 1):
            if k >= self.n:
                break
            base = k * self.s
            ps += [base, base + self.s1 / 4, base + 3 * self.s1 / 4, base + self.s1]
        shift = -L if rear_lead else L
        times = set()
        for p in ps:
            for t in (self.t_on + p / speed, self.t_on + (p + shift) / speed):
                if 0.0 < t < t_end:
                    times.add(t)
        return sorted(times)


def ref_static(P):
    """Eq. 11 partial masses and eq. 12 static deformations (positive)."""
    L = P["l_f"] + P["l_r"]
    m_bf, m_br = P["m_b"] * P["l_r"] / L, P["m_b"] * P["l_f"] / L
    g = P["g"]
    return dict(
        f1=((m_bf + P["m_f"]) * g / P["k_f1"]) ** (1 / P["n_f1"]),
        r1=((m_br + P["m_r"]) * g / P["k_r1"]) ** (1 / P["n_r1"]),
        f2=(m_bf * g / P["k_f2"]) ** (1 / P["n_f2"]),
        r2=(m_br * g / P["k_r2"]) ** (1 / P["n_r2"]),
    )


def ref_seed_state(P):
    """Eqs. 13-14."""
    ds = ref_static(P)
    L = P["l_f"] + P["l_r"]
    dxb = (P["l_f"] * ds["r2"] + P["l_r"] * ds["f2"]) / L
    dth = math.asin((ds["f2"] - ds["r2"]) / L)
    return np.array([-dxb, 0.0, dth, 0.0, -ds["f2"], 0.0, -ds["r2"], 0.0])


def make_ref_rhs(P, road: RefRoad, speed, rear_lead):
    ds = ref_static(P)
    L = P["l_f"] + P["l_r"]

    def spring(k, n, D):  # eq. 7
        return k * math.copysign(abs(D) ** n, D) if D != 0.0 else 0.0

    def damper(cu, cd, Dd):  # eqs. 8-9
        return (cu if Dd >= 0.0 else cd) * Dd

    def rhs(t, x):
        xb, vb, th, om, xf, vf, xr, vr = x
        pf = speed * (t - road.t_on)
        pr = pf + L if rear_lead else pf - L  # eq. 5: x_rd(t) = x_fd(t -/+ dt)
        zf, sf = road.z(pf)
        zr, sr = road.z(pr)
        s, c = math.sin(th), math.cos(th)
        Df1 = xf - ds["f1"] - zf
        Df2 = xb - ds["f2"] - xf - P["l_f"] * s
        Dr1 = xr - ds["r1"] - zr
        Dr2 = xb - ds["r2"] - xr + P["l_r"] * s
        Ff1 = spring(P["k_f1"], P["n_f1"], Df1) + damper(P["c_f1u"], P["c_f1d"], vf - speed * sf)
        Fr1 = spring(P["k_r1"], P["n_r1"], Dr1) + damper(P["c_r1u"], P["c_r1d"], vr - speed * sr)
        Ff2 = spring(P["k_f2"], P["n_f2"], Df2) + damper(
            P["c_f2u"], P["c_f2d"], vb - vf - P["l_f"] * c * om
        )
        Fr2 = spring(P["k_r2"], P["n_r2"], Dr2) + damper(
            P["c_r2u"], P["c_r2d"], vb - vr + P["l_r"] * c * om
        )
        g = P["g"]
        return [  # eq. 10
            vb,
            -(Ff2 + Fr2) / P["m_b"] - g,
            om,
            c / P["J"] * (Ff2 * P["l_f"] - Fr2 * P["l_r"]),
            vf,
            (Ff2 - Ff1) / P["m_f"] - g,
            vr,
            (Fr2 - Fr1) / P["m_r"] - g,
        ]

    return rhs


def reference_solution(P, road_kw, speed_kmh, x0, rear_lead, ts=TS):
    """States at `ts` (n, 8), integrated piecewise between the excitation's corners."""
    road = RefRoad(**road_kw)
    v = speed_kmh / 3.6
    rhs = make_ref_rhs(P, road, v, rear_lead)
    y = ref_seed_state(P) if x0 == "seed" else np.zeros(8)
    L = P["l_f"] + P["l_r"]
    breaks = [ts[0]] + road.corners(L, v, rear_lead, ts[-1]) + [ts[-1]]
    out = np.empty((len(ts), 8))
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b <= a:
            continue
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-11, atol=1e-13,
                        dense_output=True)
        assert sol.success, sol.message
        sel = (ts >= a) & (ts <= b)
        if sel.any():
            out[sel] = sol.sol(ts[sel]).T
        y = sol.y[:, -1]
    return out


# ---------------------------------------------------------------- the comparison
def run_jaxhump(P, road_kw, speed_kmh, x0, rear_wheel):
    veh = jaxhump.Vehicle(**P)
    road = jaxhump.Street.seed(**road_kw, rear_wheel=rear_wheel)
    res = jaxhump.simulate(veh, road, speed_kmh, T_END, ts=TS, x0=x0, max_humps=MAX_HUMPS)
    return np.asarray(res.ys)


def assert_agrees(P, road_kw, speed_kmh, x0, rear_wheel):
    ref = reference_solution(P, road_kw, speed_kmh, x0, rear_lead=rear_wheel == "seed")
    got = run_jaxhump(P, road_kw, speed_kmh, x0, rear_wheel)
    err_x = np.max(np.abs(got[:, 0] - ref[:, 0]))
    err_th = np.max(np.abs(got[:, 2] - ref[:, 2]))
    # The trajectory must really move, or agreement would mean nothing.
    assert np.ptp(ref[:, 0]) > 1e-3
    assert err_x < TOL_X, f"x_b differs by {err_x:.3g} m"
    assert err_th < TOL_THETA, f"theta differs by {err_th:.3g} rad"


SEED_ROAD = dict(h=0.02, s1=0.5, s2=0.5, A=0.0015, sigma=10.0, t_on=0.0, n_humps=1000.0)


@pytest.mark.parametrize(
    "speed_kmh, x0, rear_wheel",
    [(47.6, "seed", "lag"), (54.0, "equilibrium", "lag"), (64.0, "seed", "seed")],
)
def test_seed_vehicle_matches_reference(speed_kmh, x0, rear_wheel):
    assert_agrees(TABLE1, SEED_ROAD, speed_kmh, x0, rear_wheel)


def test_zone_start_and_end_match_reference():
    # The zone starts after t = 0.4 s and ends after 12 humps, inside the run.
    road = dict(SEED_ROAD, t_on=0.4, n_humps=12.0)
    assert_agrees(TABLE1, road, 50.0, "equilibrium", "lag")


@st.composite
def parameter_sets(draw):
    scale = st.floats(0.7, 1.3)
    P = {k: v * draw(scale) for k, v in TABLE1.items() if k != "g"}
    P["g"] = 9.81
    for n in ("n_f1", "n_r1", "n_f2", "n_r2"):
        P[n] = draw(st.floats(1.0, 1.6))
    width = draw(st.floats(0.8, 1.2))
    duty = draw(st.floats(0.3, 0.7))
    road = dict(
        h=draw(st.floats(0.01, 0.03)), s1=duty * width, s2=(1 - duty) * width,
        A=draw(st.floats(0.0, 0.002)), sigma=float(draw(st.integers(5, 12))),
        t_on=draw(st.floats(0.0, 0.5)), n_humps=float(draw(st.integers(5, 1000))),
    )
    speed = draw(st.floats(40.0, 75.0))
    x0 = draw(st.sampled_from(["seed", "equilibrium"]))
    return P, road, speed, x0


@pytest.mark.parametrize("rear_wheel", ["lag", "seed"])
@settings(max_examples=2, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(case=parameter_sets())
def test_random_parameters_match_reference(rear_wheel, case):
    P, road, speed, x0 = case
    assert_agrees(P, road, speed, x0, rear_wheel)
