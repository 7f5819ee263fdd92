"""Physics of the core model: equilibrium, linear limit, modes, energy, smoothing, the road.

Every simulation here uses the same save times, tolerances and hump bound, so that they
share one compiled solve (smoothing widths are static and each costs one compilation).
"""

from __future__ import annotations

import dataclasses
import functools

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

import jaxhump

T_END = 2.0
TS = np.linspace(0.0, T_END, 201)
MAX_HUMPS = 64
SEED = jaxhump.Vehicle()
FLAT = jaxhump.Street.seed(h=0.0, A=0.0)
ROAD = jaxhump.Street.seed()


def sim(vehicle, road, speed_kmh, **kw):
    return jaxhump.simulate(vehicle, road, speed_kmh, T_END, ts=TS, max_humps=MAX_HUMPS, **kw)


# ---------------------------------------------------------------- equilibrium
@pytest.mark.parametrize("scale", [1.0, 0.8, 1.25])
def test_zero_state_is_static_equilibrium(scale):
    veh = dataclasses.replace(SEED, m_b=SEED.m_b * scale, k_f2=SEED.k_f2 / scale,
                              n_r1=SEED.n_r1 * scale, l_f=SEED.l_f * scale)
    args = jaxhump.ModelArgs(veh, FLAT, jnp.asarray(15.0))
    dy = np.asarray(jaxhump.vector_field(0.3, jnp.zeros(8), args))
    assert np.max(np.abs(dy)) < 1e-11 * float(veh.g)


def test_equilibrium_stays_put_on_flat_road():
    res = sim(SEED, FLAT, 54.0, x0="equilibrium")
    assert np.max(np.abs(np.asarray(res.ys))) < 1e-12
    assert np.max(np.abs(np.asarray(res.body_acc))) < 1e-10


def test_seed_initial_condition_is_eq14():
    y0 = np.asarray(SEED.seed_initial_state())
    ds = SEED.static_deflections()
    # The seed's start is about 0.3 m below the equilibrium (SPEC.md).
    assert -0.35 < y0[0] < -0.25
    assert y0[4] == pytest.approx(-float(ds.f2)) and y0[6] == pytest.approx(-float(ds.r2))
    # Eq. 13: the body line through the two suspension tops.
    L = float(SEED.wheelbase)
    assert np.sin(y0[2]) == pytest.approx(float(ds.f2 - ds.r2) / L)


@pytest.mark.parametrize("cars", ["presets", "random"])
def test_set_up_on_the_host_has_jaxs_bits(cars):
    # scan_speeds reads the vehicle and road in NumPy (`on_host`) for its set-up: the same
    # bits as JAX's eager operations, the seed state's arcsine left to XLA.
    from jaxhump.core.validation import on_host
    from jaxhump.model import vehicles

    rng = np.random.default_rng(7)
    cars = [vehicles.preset(n) for n in vehicles.PRESETS] if cars == "presets" else [
        dataclasses.replace(SEED, m_b=1180.0 * rng.uniform(0.5, 2.0),
                            l_f=1.123 * rng.uniform(0.7, 1.3),
                            k_f2=float(SEED.k_f2) * rng.uniform(0.5, 2.0),
                            k_r1=float(SEED.k_r1) * rng.uniform(0.5, 2.0),
                            n_f2=rng.choice([1.0, 1.1, 1.25, 1.5]),
                            n_r2=rng.choice([1.0, 1.3, 1.5]), n_r1=rng.choice([1.0, 1.7]))
        for _ in range(40)]
    for car in cars:
        host = on_host(car)
        assert isinstance(host.m_b, np.ndarray)
        device, on_cpu = car.seed_initial_state(), host.seed_initial_state()
        assert isinstance(on_cpu, np.ndarray) and on_cpu.shape == (8,)
        np.testing.assert_array_equal(on_cpu, np.asarray(device))
        for a, b in zip(jax.tree.leaves(host.static_deflections()),
                        jax.tree.leaves(car.static_deflections()), strict=True):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    road = jaxhump.Street.seed_from_width_duty(1.3, 0.37)
    speeds = np.linspace(10.0, 30.0, 7)
    assert np.array_equal(on_host(road).hump_period(speeds), np.asarray(road.hump_period(speeds)))


# ---------------------------------------------------------------- linear limit
def linear_vehicle():
    kw = {n: 1.0 for n in ("n_f1", "n_r1", "n_f2", "n_r2")}
    for a in ("f1", "r1", "f2", "r2"):
        kw[f"c_{a}d"] = getattr(SEED, f"c_{a}u")
    return dataclasses.replace(SEED, **kw)


def linear_system_matrix(veh):
    """State matrix of the linear limit, built by hand from eq. 6 (small theta).

    Deformation rates d = B q with q = (x_b, theta, x_f, x_r) and d = (f2, r2, f1, r1);
    generalised forces -B^T (K d + C d'), so M q'' = -B^T K B q - B^T C B q'.
    """
    p = {f.name: float(getattr(veh, f.name)) for f in dataclasses.fields(veh)}
    B = np.array([[1, -p["l_f"], -1, 0], [1, p["l_r"], 0, -1], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    K = B.T @ np.diag([p["k_f2"], p["k_r2"], p["k_f1"], p["k_r1"]]) @ B
    C = B.T @ np.diag([p["c_f2u"], p["c_r2u"], p["c_f1u"], p["c_r1u"]]) @ B
    Minv = np.diag(1.0 / np.array([p["m_b"], p["J"], p["m_f"], p["m_r"]]))
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ C]])
    # (q, q') -> state order [x_b, xdot_b, theta, thetadot, x_f, xdot_f, x_r, xdot_r]
    perm = [0, 4, 1, 5, 2, 6, 3, 7]
    return A[np.ix_(perm, perm)]


def test_linear_limit_matches_matrix_exponential():
    veh = linear_vehicle()
    y0 = np.array([1e-3, 0.0, 1e-3, -2e-3, 5e-4, 0.0, -5e-4, 1e-2])
    res = sim(veh, FLAT, 54.0, x0=y0)
    A = linear_system_matrix(veh)
    expected = np.stack([scipy.linalg.expm(A * t) @ y0 for t in TS])
    got = np.asarray(res.ys)
    # What is left is sin/cos of theta (relative theta**2 ~ 1e-6 of the 1e-3 motion) and
    # the solver's rtol 1e-8: each state within 1e-5 of its own amplitude.
    err = np.max(np.abs(got - expected), axis=0)
    assert np.all(err < 1e-5 * np.max(np.abs(expected), axis=0)), err
    assert np.max(np.abs(expected[:, 0])) > 5e-4


def test_linear_limit_forced_by_the_roughness_sine_matches_matrix_exponential():
    """Road = the sine alone; each wheel's input comes from its own harmonic generator.

    The generator `(s, c)' = omega (c, -s)` gives `z = A s`, `z' = A omega c`; the rear
    one is switched on when the rear wheel enters the zone, at t = L / v.
    """
    veh = linear_vehicle()
    road = jaxhump.Street.seed(h=0.0, A=0.0015, sigma=10.0)
    v = 54.0 * jaxhump.KMH_TO_MS
    omega = 2 * np.pi * 10.0 / 1.0 * v
    p = {f.name: float(getattr(veh, f.name)) for f in dataclasses.fields(veh)}
    M = np.zeros((12, 12))
    M[:8, :8] = linear_system_matrix(veh)
    gen = np.array([[0.0, omega], [-omega, 0.0]])
    M[8:10, 8:10] = gen
    M[10:12, 10:12] = gen
    A_r = 0.0015
    # Tire force on each wheel from the road: + (k z + c z') / m.
    M[5, 8] = p["k_f1"] * A_r / p["m_f"]
    M[5, 9] = p["c_f1u"] * A_r * omega / p["m_f"]
    M[7, 10] = p["k_r1"] * A_r / p["m_r"]
    M[7, 11] = p["c_r1u"] * A_r * omega / p["m_r"]
    t_rear = float(veh.wheelbase) / v
    z0 = np.zeros(12)
    z0[9] = 1.0  # front generator: s = sin(omega t) = 0, c = 1 at t = 0
    z_rear = scipy.linalg.expm(M * t_rear) @ z0
    z_rear[11] = 1.0
    expected = np.stack([
        (scipy.linalg.expm(M * t) @ z0 if t < t_rear else
         scipy.linalg.expm(M * (t - t_rear)) @ z_rear)[:8] for t in TS])
    got = np.asarray(sim(veh, road, 54.0, x0="equilibrium").ys)
    err = np.max(np.abs(got - expected), axis=0)
    assert np.max(np.abs(expected[:, 0])) > 1e-6
    assert np.all(err < 1e-5 * np.max(np.abs(expected), axis=0)), err


def test_linear_limit_jacobian_is_the_hand_built_matrix():
    veh = linear_vehicle()
    args = jaxhump.ModelArgs(veh, FLAT, jnp.asarray(15.0))
    jac = jax.jacfwd(lambda y: jaxhump.vector_field(0.0, y, args))(jnp.zeros(8))
    np.testing.assert_allclose(np.asarray(jac), linear_system_matrix(veh), rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------- modes
def test_modes_of_seed_model_are_those_of_spec():
    # The dampers switch at zero relative velocity, so the exact model has no Jacobian
    # there; the smoothed model's (any eps << velocities) has the mean coefficient
    # (c_u + c_d) / 2, which is the linearisation SPEC.md quotes.
    args = jaxhump.ModelArgs(SEED, FLAT, jnp.asarray(15.0), smoothing=1e-7)
    jac = np.asarray(jax.jacfwd(lambda y: jaxhump.vector_field(0.0, y, args))(jnp.zeros(8)))
    lam = np.linalg.eigvals(jac)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    f_n = np.abs(lam) / (2 * np.pi)  # undamped natural frequency, Hz
    f_d = lam.imag / (2 * np.pi)  # damped frequency, Hz
    zeta = -lam.real / np.abs(lam)
    assert f_n[0] == pytest.approx(0.63, abs=0.005) and zeta[0] == pytest.approx(0.011, abs=5e-4)
    assert f_n[1] == pytest.approx(1.05, abs=0.005) and zeta[1] == pytest.approx(0.017, abs=5e-4)
    assert np.all((f_d[2:] > 4.8) & (f_d[2:] < 4.95))
    np.testing.assert_allclose(zeta[2:], 0.17, atol=2e-3)
    # Body free oscillations decay with time constants of roughly 24 s and 9 s.
    tau = -1.0 / lam.real
    assert 20 < tau[0] < 28 and 7 < tau[1] < 11


# ---------------------------------------------------------------- energy balance
def energy(veh, y, fr):
    kinetic = 0.5 * (veh.m_b * y[1] ** 2 + veh.J * y[3] ** 2 + veh.m_f * y[5] ** 2
                     + veh.m_r * y[7] ** 2)
    k = {"f1": veh.k_f1, "f2": veh.k_f2, "r1": veh.k_r1, "r2": veh.k_r2}
    n = {"f1": veh.n_f1, "f2": veh.n_f2, "r1": veh.n_r1, "r2": veh.n_r2}
    springs = sum(k[a] * jnp.abs(fr.D[a]) ** (n[a] + 1) / (n[a] + 1) for a in k)
    gravity = veh.g * (veh.m_b * y[0] + veh.m_f * y[4] + veh.m_r * y[6])
    return kinetic + springs + gravity


def test_energy_balance():
    """E(t) - E(0) = road work - damper dissipation, powers integrated with the state."""
    veh, road, v = SEED, ROAD, 54.0 * jaxhump.KMH_TO_MS
    args = jaxhump.ModelArgs(veh, road, jnp.asarray(v))

    def augmented(t, z, args):
        y = z[:8]
        fr = jaxhump.forces(t, y, args)
        _, xd_fd, _, xd_rd = fr.road
        tire_f = fr.F_s["f1"] + fr.F_c["f1"]
        tire_r = fr.F_s["r1"] + fr.F_c["r1"]
        # The tire forces act on the road; the road's motion does work against them.
        p_road = -(tire_f * xd_fd + tire_r * xd_rd)
        p_damp = sum(fr.F_c[a] * fr.Ddot[a] for a in fr.F_c)
        return jnp.concatenate([jaxhump.vector_field(t, y, args), jnp.stack([p_road, p_damp])])

    @jax.jit
    def run(y0):
        jumps = road.kink_times(jnp.asarray(v), veh.wheelbase, 0.0, T_END, MAX_HUMPS)
        ctrl = diffrax.ClipStepSizeController(
            diffrax.PIDController(rtol=1e-10, atol=1e-12), jump_ts=jumps)
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(augmented), diffrax.Dopri8(), 0.0, T_END, None,
            jnp.concatenate([y0, jnp.zeros(2)]), args, saveat=diffrax.SaveAt(ts=TS),
            stepsize_controller=ctrl, max_steps=100_000)
        return sol.ys

    for x0 in ("equilibrium", "seed"):
        zs = run(jaxhump.initial_state(veh, x0))
        ys, w_road, w_damp = zs[:, :8], zs[:, 8], zs[:, 9]
        E = jax.vmap(lambda t, y: energy(veh, y, jaxhump.forces(t, y, args)))(TS, ys)
        balance = np.asarray((E - E[0]) - (w_road - w_damp))
        scale = float(jnp.max(jnp.abs(w_damp)))
        assert scale > 1.0  # J: the dampers really work
        assert np.all(np.asarray(w_damp)[1:] > 0.0)
        assert np.max(np.abs(balance)) < 1e-7 * max(scale, float(jnp.max(jnp.abs(w_road))))


# ---------------------------------------------------------------- smoothing
def test_smoothed_model_converges_to_exact():
    exact = np.asarray(sim(SEED, ROAD, 54.0).ys)
    errors = []
    for eps in (1e-2, 1e-3, 1e-4):
        ys = np.asarray(sim(SEED, ROAD, 54.0, smoothing=eps).ys)
        errors.append(np.max(np.abs(ys[:, 0] - exact[:, 0])))
    # Each tenfold smaller eps shrinks the body heave error at least threefold.
    assert errors[1] < errors[0] / 3 and errors[2] < errors[1] / 3, errors
    assert errors[2] < 1e-6


def test_smoothed_forces_converge_pointwise():
    rng = np.random.default_rng(0)
    y = jnp.asarray(rng.normal(scale=[1e-2, 0.1, 1e-2, 0.1, 1e-2, 0.3, 1e-2, 0.3]))
    exact = jaxhump.vector_field(0.37, y, jaxhump.ModelArgs(SEED, ROAD, jnp.asarray(15.0)))
    errs = [
        float(jnp.max(jnp.abs(jaxhump.vector_field(
            0.37, y, jaxhump.ModelArgs(SEED, ROAD, jnp.asarray(15.0), smoothing=e)) - exact)))
        for e in (1e-2, 1e-4, 1e-6)
    ]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-6


# ---------------------------------------------------------------- the springs' power
POWER_BASES = np.geomspace(1e-4, 0.5, 97)


@pytest.mark.parametrize("denominator", [4, 8])
@pytest.mark.parametrize("p", [0.0, 0.125, 0.25, 0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 2.625, 3.0,
                               1.3, 0.8, -0.125, 3.25])
def test_springs_power_is_within_a_few_ulp_of_the_long_double_power(p, denominator):
    from jaxhump.model.vector_field import _power

    y = np.asarray(_power(jnp.asarray(POWER_BASES), jnp.asarray(p), denominator))
    ref = POWER_BASES.astype(np.longdouble) ** np.longdouble(p)
    ulp = np.abs((y.astype(np.longdouble) - ref) / ref) / np.finfo(np.float64).eps
    # The roots' products are within a few ulp; exp(p log a) adds |p log a| ulp.
    roots = (p * denominator) % 1 == 0 and 0 <= p <= 3
    bound = 4.0 if roots else 4.0 + np.abs(p * np.log(POWER_BASES))
    assert np.all(ulp < bound), (p, float(np.max(ulp)))


def test_springs_quarter_powers_are_taken_from_square_roots():
    from jaxhump.model.vector_field import _power

    a = jnp.asarray(POWER_BASES)
    s = jnp.sqrt(a)
    for p, form in ((1.0, a), (1.5, a * s), (1.25, a * jnp.sqrt(s)), (2.0, a * a)):
        np.testing.assert_array_equal(np.asarray(_power(a, jnp.asarray(p), 4)), form)
    # Not a quarter: exp(p log a), which differs from the roots in the last bits.
    np.testing.assert_array_equal(np.asarray(_power(a, jnp.asarray(1.3), 4)),
                                  np.asarray(jnp.exp(1.3 * jnp.log(a))))


def test_springs_power_is_the_same_to_the_bit_traced_constant_or_batched():
    from jaxhump.model.vector_field import _power

    a = jnp.asarray(POWER_BASES)
    for p in (1.25, 1.3):
        traced = jax.jit(lambda a, p: _power(a, p, 4))(a, jnp.asarray(p))
        constant = jax.jit(functools.partial(lambda a, p: _power(a, jnp.asarray(p), 4), p=p))(a)
        batched = jax.vmap(lambda p: _power(a, p, 4))(jnp.asarray([1.25, 1.3]))
        np.testing.assert_array_equal(traced, constant)
        np.testing.assert_array_equal(traced, batched[(1.25, 1.3).index(p)])
    # The vector field too: a vehicle whose exponents vary under vmap gets the same forces.
    y = jnp.asarray(np.random.default_rng(1).normal(scale=1e-2, size=8))
    f = jaxhump.vector_field(0.3, y, jaxhump.ModelArgs(SEED, ROAD, jnp.asarray(15.0)))
    other = dataclasses.replace(SEED, n_f2=1.4)
    stacked = jax.tree.map(lambda u, w: jnp.stack([u, w]), SEED, other)
    fs = jax.vmap(lambda veh: jaxhump.vector_field(
        0.3, y, jaxhump.ModelArgs(veh, ROAD, jnp.asarray(15.0))))(stacked)
    np.testing.assert_array_equal(fs[0], f)


@pytest.mark.parametrize("p", [1.25, 1.5, 1.3])
def test_springs_power_derivatives_are_those_of_the_power(p):
    from jaxhump.model.vector_field import _power

    a = jnp.asarray(POWER_BASES)

    def ours(a, p):
        return jnp.sum(jnp.sin(_power(a, p, 4)))

    def reference(a, p):
        return jnp.sum(jnp.sin(a ** p))

    got = jax.grad(ours, argnums=(0, 1))(a, jnp.asarray(p))
    want = jax.grad(reference, argnums=(0, 1))(a, jnp.asarray(p))
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=1e-13)
    # Forward mode over the base alone, the sensitivities' use, and a second derivative.
    _, t = jax.jvp(lambda a: _power(a, jnp.asarray(p), 4), (a,), (jnp.ones_like(a),))
    np.testing.assert_allclose(t, p * a ** (p - 1.0), rtol=1e-13)
    second = jax.grad(jax.grad(lambda x: _power(x, jnp.asarray(p), 4)))(0.03)
    np.testing.assert_allclose(second, p * (p - 1.0) * 0.03 ** (p - 2.0), rtol=1e-12)


def test_power_forms_decided_before_tracing_give_the_programs_own_choice_to_the_bit():
    assert jaxhump.power_forms(SEED) == (True, True, True, True)
    odd = dataclasses.replace(SEED, n_f2=1.4)
    assert jaxhump.power_forms(odd) == (True, False, True, True)
    # The smoothed model's power is (n - 1) / 2: an eighth for the seed's quarters.
    assert jaxhump.power_forms(SEED, 1e-3) == (True, True, True, True)
    # A stacked fleet: True only where every vehicle's exponent allows the roots.
    stacked = jax.tree.map(lambda u, w: jnp.stack([u, w]), SEED, odd)
    assert jaxhump.power_forms(stacked) == (True, False, True, True)
    # Traced exponents: left to the program.
    seen = []
    jax.jit(lambda veh: seen.append(jaxhump.power_forms(veh)) or veh.n_f1)(SEED)
    assert seen == [None]

    y = jnp.asarray(np.random.default_rng(2).normal(scale=1e-2, size=(16, 8)))
    t = jnp.linspace(0.0, 0.5, 16)

    @functools.partial(jax.jit, static_argnums=1)
    def field(veh, forms):
        args = jaxhump.ModelArgs(veh, ROAD, jnp.asarray(15.0), power_forms=forms)
        return jax.vmap(lambda t, y: jaxhump.vector_field(t, y, args))(t, y)

    for veh in (SEED, odd):
        np.testing.assert_array_equal(field(veh, jaxhump.power_forms(veh)), field(veh, None))
    # Forms that do not fit the exponents give NaN, never a wrong force.
    assert np.all(np.isnan(np.asarray(field(odd, (True,) * 4))[:, 5]))
    # The derivative in an exponent is the power's with the forms decided too.
    def sq(n, forms):
        veh = dataclasses.replace(SEED, n_f2=n)
        args = jaxhump.ModelArgs(veh, ROAD, jnp.asarray(15.0), power_forms=forms)
        return jnp.sum(jaxhump.vector_field(0.2, y[3], args) ** 2)
    np.testing.assert_array_equal(jax.grad(sq)(jnp.asarray(1.5), (True,) * 4),
                                  jax.grad(sq)(jnp.asarray(1.5), None))


def test_resolved_options_carry_the_vehicles_power_forms():
    opts = jaxhump.SolverOptions().resolved(span=1.0, max_humps=0)
    assert opts.power_forms is None
    odd = dataclasses.replace(SEED, n_r1=0.9)
    opts = jaxhump.SolverOptions().resolved(span=1.0, max_humps=0, vehicle=odd)
    assert opts.power_forms == (True, True, False, True)
    with pytest.raises(TypeError, match="power_forms"):
        jaxhump.SolverOptions(power_forms=(True, False))


# ---------------------------------------------------------------- the road
def exact_trapezoid(p, h, s1, s2):
    s = s1 + s2
    u = np.mod(p, s)
    a = s1 / 4
    return np.where(u < a, h * u / a, np.where(u < s1 - a, h, np.where(u < s1, h * (s1 - u) / a, 0.0)))


@pytest.mark.parametrize("duty", [0.3, 0.5, 0.65])
def test_exact_trapezoid_shape_and_duty(duty):
    road = jaxhump.Street.seed_from_width_duty(1.2, duty, h=0.03, A=0.0)
    p = np.linspace(0.0, 6.0, 24001)
    z, _ = road.height(jnp.asarray(p))
    np.testing.assert_allclose(np.asarray(z), exact_trapezoid(p, 0.03, 1.2 * duty, 1.2 * (1 - duty)),
                               atol=1e-14)
    assert np.mean(np.asarray(z)[:-1] > 1e-12) == pytest.approx(duty, abs=1e-3)
    assert float(road.humps[0].s1 / road.period_length) == pytest.approx(duty) and float(road.period_length) == pytest.approx(1.2)
    assert float(road.hump_period(15.0)) == pytest.approx(1.2 / 15.0)


@pytest.mark.parametrize("corner_width", [0.0, 0.02])
def test_slope_is_derivative_of_height(corner_width):
    road = jaxhump.Street.seed(s1=0.45, s2=0.55, corner_width=corner_width)
    p = np.linspace(-0.3, 4.0, 2001) + 1e-4
    d = 1e-6
    z_plus, _ = road.height(jnp.asarray(p + d))
    z_minus, _ = road.height(jnp.asarray(p - d))
    _, slope = road.height(jnp.asarray(p))
    fd = (np.asarray(z_plus) - np.asarray(z_minus)) / (2 * d)
    corners = np.concatenate([[0.0], (np.arange(5)[:, None] + np.array([0, .25, .75, 1.0]) * 0.45
                                      / 1.0).ravel()])
    away = np.min(np.abs(p[:, None] - corners[None, :]), axis=1) > 2 * d
    np.testing.assert_allclose(np.asarray(slope)[away], fd[away], atol=1e-6)
    # The analytic time derivative under the wheel is speed times the slope.
    v = 12.0
    _, xd_fd, _, _ = road.wheel_inputs(jnp.asarray(p / v), v, 2.5)
    np.testing.assert_allclose(np.asarray(xd_fd), v * np.asarray(slope), rtol=1e-9, atol=1e-9)


def test_rear_wheel_lag_and_seed_sign():
    L, v = float(SEED.wheelbase), 15.0
    t = np.linspace(0.0, 1.0, 501)
    lag = jaxhump.Street.seed(t_on=0.2)
    seed = jaxhump.Street.seed(t_on=0.2, rear_wheel="seed")
    x_fd, _, x_rd, _ = lag.wheel_inputs(jnp.asarray(t), v, L)
    x_fd_later, _, _, _ = lag.wheel_inputs(jnp.asarray(t - L / v), v, L)
    np.testing.assert_allclose(np.asarray(x_rd), np.asarray(x_fd_later), atol=1e-15)
    _, _, x_rd_seed, _ = seed.wheel_inputs(jnp.asarray(t), v, L)
    x_fd_ahead, _, _, _ = seed.wheel_inputs(jnp.asarray(t + L / v), v, L)
    np.testing.assert_allclose(np.asarray(x_rd_seed), np.asarray(x_fd_ahead), atol=1e-15)
    # With the physical lag the rear wheel is still on the flat road when the front one
    # is on the first hump.
    assert np.all(np.asarray(x_rd)[t < 0.2 + L / v] == 0.0)
    assert np.any(np.asarray(x_fd)[t < 0.2 + L / v] > 0.0)


@pytest.mark.parametrize("corner_width", [0.0, 0.02])
def test_flat_before_zone_and_after_last_hump(corner_width):
    road = jaxhump.Street.seed(t_on=1.0, n_humps=3, corner_width=corner_width)
    w = corner_width / 2
    p = np.linspace(-2.0, 6.0, 8001)
    z, dz = road.height(jnp.asarray(p))
    outside = (p < -w) | (p > 3.0 + w)
    assert np.all(np.asarray(z)[outside] == 0.0) and np.all(np.asarray(dz)[outside] == 0.0)
    assert np.max(np.asarray(z)[(p > 0) & (p < 3)]) > 0.02
    assert float(road.n_periods * road.period_length) == pytest.approx(3.0)


def test_rounded_corners_converge_and_have_continuous_slope():
    p = np.linspace(-0.2, 3.0, 64001)
    exact_z, exact_dz = (np.asarray(a) for a in jaxhump.Street.seed().height(jnp.asarray(p)))
    errs = []
    for w in (0.04, 0.02, 0.01, 0.005):
        z, dz = (np.asarray(a) for a in jaxhump.Street.seed(corner_width=w).height(jnp.asarray(p)))
        errs.append(np.max(np.abs(z - exact_z)))
        # Continuous slope: neighbouring samples differ by O(grid), never by a jump.
        assert np.max(np.abs(np.diff(dz))) < 0.2 * np.max(np.abs(np.diff(exact_dz)))
        assert np.max(z) <= 0.02 + 0.0015 + 1e-12
    # The height error is proportional to the corner width.
    np.testing.assert_allclose(np.array(errs[:-1]) / np.array(errs[1:]), 2.0, rtol=0.1)
    assert errs[-1] < 0.1 * 0.005


def test_rounded_road_is_smooth_in_layout():
    # d z / d s1 at a fixed position: continuous across a range of s1 (no jumps).
    p = jnp.asarray(2.3)

    def z_of(s1):
        return jaxhump.Street.seed(s1=s1, s2=1.0 - s1, corner_width=0.02).height(p)[0]

    s1 = jnp.linspace(0.3, 0.7, 4001)
    dz = np.asarray(jax.vmap(jax.grad(z_of))(s1))
    assert np.max(np.abs(np.diff(dz))) < 0.05 * np.max(np.abs(dz))


@pytest.mark.parametrize("rear_wheel", ["lag", "seed"])
def test_corner_times_given_to_the_controller_cover_both_wheels(rear_wheel):
    from jaxhump.road.abstract import hump_count_bound

    road = jaxhump.Street.seed(s1=0.4, s2=0.4, t_on=0.1, rear_wheel=rear_wheel)
    # t1 such that a list that reaches only one wheelbase ahead would miss a hump.
    L, v, t0, t1 = float(SEED.wheelbase), 60 / 3.6, 0.3, 1.524
    n = hump_count_bound(v, t0, t1, 0.8, L)
    got = np.asarray(road.kink_times(jnp.asarray(v), L, t0, t1, n))
    got = got[np.isfinite(got)]
    shift = L if rear_wheel == "lag" else -L
    corners = (np.arange(200)[:, None] * 0.8 + np.array([0.0, 0.1, 0.3, 0.4])).ravel()
    want = np.concatenate([0.1 + corners / v, 0.1 + (corners + shift) / v])
    want = np.sort(want[(want >= t0) & (want <= t1)])
    assert len(want) > 100
    # Every corner of either wheel is listed, and nothing else (the zone's start edge
    # coincides with the first hump's first corner).
    assert np.max(np.min(np.abs(want[:, None] - got[None, :]), axis=1)) < 1e-12
    assert np.max(np.min(np.abs(got[:, None] - want[None, :]), axis=1)) < 1e-12
