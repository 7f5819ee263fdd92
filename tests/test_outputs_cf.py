"""The netCDF and zarr files jaxhump writes follow CF-style conventions and carry their settings.

Each output is written as jaxhump writes it (a scan by `jaxhump.save_scan`, a comfort scan as
`jaxhump comfort` writes it, a sweep store by `jaxhump.run_sweep`), then opened with plain
xarray, as another tool would open it, and checked:

- every data variable and every coordinate has `units` and `long_name` attributes;
- the dataset's attributes give the settings that produced it: the vehicle (`vehicle` or
  `vehicle_*`), the road (`road` or `road_*`), the solver (`solver` or `solver_*`) and
  `jaxhump_version`;
- a sweep store also carries a schema version (`schema_version`, or `<name>_version` of the
  store's layout such as `jaxhump_sweep_version`).

Settings are tiny (fixed RK4 steps of 1 ms, well under a second of simulated time): the
values do not matter here, only what the files say about them.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr

import jaxhump

VEHICLE = jaxhump.Vehicle()
ROAD = jaxhump.Street.seed()
SCHEMA_KEY = re.compile(r"(^|_)(schema|store|sweep)_version$")


def missing_cf(ds: xr.Dataset) -> list[str]:
    """`name.attr` for each data variable or coordinate without `units` or `long_name`."""
    return [f"{name}.{attr}" for name in [*ds.data_vars, *ds.coords]
            for attr in ("units", "long_name") if attr not in ds[name].attrs]


def missing_settings(attrs: dict) -> list[str]:
    """The settings (vehicle, road, solver, jaxhump_version) the attributes do not give."""
    missing = [group for group in ("vehicle", "road", "solver")
               if not any(k == group or k.startswith(group + "_") for k in attrs)]
    if "jaxhump_version" not in attrs:
        missing.append("jaxhump_version")
    elif attrs["jaxhump_version"] != jaxhump.__version__:
        missing.append(f"jaxhump_version = {jaxhump.__version__!r}")
    return missing


# ----------------------------------------------------------------------- the outputs


@pytest.fixture(scope="module")
def scan_file(tmp_path_factory):
    ds = jaxhump.scan_speeds(VEHICLE, ROAD, np.array([50.0, 60.0]), t_end=0.7, dt=1e-3,
                             progress=False)
    path = jaxhump.save_scan(ds, tmp_path_factory.mktemp("scan") / "scan.nc")
    with xr.open_dataset(path) as opened:
        yield opened.load()


@pytest.fixture(scope="module")
def comfort_file(tmp_path_factory):
    ds = jaxhump.comfort_vs_speed(VEHICLE, ROAD, [40.0, 50.0], n_humps=2, t_settle=0.2,
                                  dt=1e-3, progress=False)
    assert isinstance(ds, xr.Dataset)
    path = tmp_path_factory.mktemp("comfort") / "comfort_vs_speed.nc"
    ds.to_netcdf(path)  # as `jaxhump comfort` writes comfort_vs_speed.nc
    with xr.open_dataset(path) as opened:
        yield opened.load()


@pytest.fixture(scope="module")
def sweep_store(tmp_path_factory):
    store = tmp_path_factory.mktemp("sweep") / "sweep.zarr"
    settings = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
    jaxhump.run_sweep(jaxhump.SweepGrid(speed=[45.0, 50.0], width=[1.0]), store,
                      settings=settings, workers=0, chunk_size=2, progress=False)
    with xr.open_zarr(store) as opened:
        yield opened.load()


# ----------------------------------------------------------------------- the checks


def test_the_checks_catch_what_is_missing():
    bare = xr.Dataset({"a": ("x", [1.0], {"units": "m"})}, coords={"x": ("x", [0.0])})
    assert missing_cf(bare) == ["a.long_name", "x.units", "x.long_name"]
    assert missing_settings({"vehicle_m_b": 1.0, "road": "{}"}) == ["solver", "jaxhump_version"]
    full = {"vehicle": "{}", "road_h": 0.02, "solver": "Dopri8",
            "jaxhump_version": jaxhump.__version__}
    assert missing_settings(full) == []
    assert SCHEMA_KEY.search("jaxhump_sweep_version") and SCHEMA_KEY.search("schema_version")
    assert not SCHEMA_KEY.search("jaxhump_version")


def test_scan_netcdf_has_units_and_long_names(scan_file):
    assert missing_cf(scan_file) == []


def test_scan_netcdf_carries_its_settings(scan_file):
    assert missing_settings(scan_file.attrs) == []


def test_comfort_netcdf_has_units_and_long_names(comfort_file):
    assert missing_cf(comfort_file) == []


def test_comfort_netcdf_carries_its_settings(comfort_file):
    assert missing_settings(comfort_file.attrs) == []


def test_sweep_store_has_units_and_long_names(sweep_store):
    assert missing_cf(sweep_store) == []


def test_sweep_store_carries_its_settings(sweep_store):
    assert missing_settings(sweep_store.attrs) == []


def test_sweep_store_has_a_schema_version(sweep_store):
    keys = [k for k in sweep_store.attrs if SCHEMA_KEY.search(k)]
    assert keys, f"no schema version among the store's attributes {sorted(sweep_store.attrs)}"
    assert all(str(sweep_store.attrs[k]).strip() for k in keys)
