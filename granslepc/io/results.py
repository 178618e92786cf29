"""HDF5 result files with full provenance, written atomically (temporary file, then rename) by rank 0."""
from __future__ import annotations

import contextlib
import dataclasses
import json
import os

import numpy as np

from ..errors import InputError
from ..files import atomic_path, atomic_write
from .netcdf import (ATLAS_TITLE, BASE_UNITS, CHANNEL_TITLE, CRITICAL_TITLE, DISPERSION_TITLE, MODE_TITLE, SIGMA_UNITS,
                     SPECTRUM_TITLE, cf_variables, finite, flag_attrs, netcdf_image, provenance, relation_attrs,
                     set_attrs)


def open(path: str, group: str | None = None):  # noqa: A001 (granslepc.io.results.open, as the issue names it)
    """Any granslepc result file (spectrum, atlas, sweep, mode) as an xarray Dataset (engine h5netcdf);
    `group`: a sub-group of a spectrum file (eigenfunctions, baseflow, rejected) or of an atlas (profiles)."""
    import builtins

    import xarray as xr
    if not os.path.isfile(path):
        raise InputError(f"result file {path!r} does not exist")
    with builtins.open(path, "rb") as fh:
        if fh.read(8) != b"\x89HDF\r\n\x1a\n":
            raise InputError(f"{path!r} is not an HDF5 file")
    return xr.open_dataset(path, engine="h5netcdf", group=group)


@contextlib.contextmanager
def _atomic(path: str):
    """An h5py.File on a temporary name, renamed to `path` only when the block completes without error."""
    import h5py
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as fh:
            yield fh


def dataset(image: bytes):
    """The Dataset that :func:`open` gives for a file holding `image` (a result built in memory), loaded."""
    import io

    import xarray as xr
    with xr.open_dataset(io.BytesIO(image), engine="h5netcdf") as ds:
        return ds.load()


def write_spectrum(path: str, spectrum, params: dict) -> None:
    """The spectrum file (:func:`spectrum_image`), written atomically."""
    atomic_write(path, spectrum_image(spectrum, params))


def spectrum_image(spectrum, params: dict) -> bytes:
    """Modes (eigenvalue, error, kind, eigenfunctions), the rejected eigenvalues, the continuous spectrum, base-flow
    profiles on the grid, parameters and provenance, as the bytes of an HDF5 file built in memory. z and mode are
    dimension scales."""
    import io

    import h5py
    from ..stability.refinement import LIMITS
    from ..stability.spectrum import FIELD_NAMES, KINDS
    limits = ("none", *LIMITS)   # a mode's limit: 'none' where it is physical
    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    modes = spectrum.modes
    image = io.BytesIO()
    with h5py.File(image, "w") as fh:
        set_attrs(fh, provenance({"title": SPECTRUM_TITLE, **params, **dataclasses.asdict(flow.material),
                               **flow.summary(), **{f"solver_{k}": v for k, v in spectrum.info.items()}}))
        zs = fh.create_dataset("z", data=z)
        zs.attrs.update({"units": "d", "long_name": "height above the plane (grain diameters)"})
        zs.make_scale("z")
        ms = fh.create_dataset("mode", data=np.arange(len(modes)))
        ms.attrs.update({"long_name": "mode index, rightmost first", "units": "1"})
        ms.make_scale("mode")
        def table(group, entries: dict, scales):
            """Datasets {name: (values, long_name, units)} over the dimension scales, complex ones with parts."""
            rows = {name: (None, data, {"long_name": long_name, "units": units})
                    for name, (data, long_name, units) in entries.items()}
            for name, (_, data, attrs) in cf_variables(rows).items():
                ds = group.create_dataset(name, data=data)
                ds.attrs.update(attrs)
                for axis, scale in enumerate(scales):
                    ds.dims[axis].attach_scale(scale)

        table(fh, {"eigenvalues": (np.array([m.sigma for m in modes], dtype=complex),
                                   "sigma, Im >= 0 (its conjugate is the mirror mode)", SIGMA_UNITS),
                   "eigenvalue_error": (np.array([m.error for m in modes]), "|sigma(n) - sigma(n/1.5)|", SIGMA_UNITS),
                   "residual": (np.array([m.residual for m in modes]), "relative residual", "1"),
                   "kind": (np.array([KINDS.index(m.kind) for m in modes], dtype=np.int8), "mode kind", "1"),
                   "physical": (np.array([m.physical for m in modes], dtype=np.int8), "kind == physical (1) or not (0)",
                                "1"),
                   "limit": (np.array([limits.index(m.limit or "none") for m in modes], dtype=np.int8),
                             "why an unresolved mode is unresolved (its error stalled, or n reached the bound)", "1"),
                   "n": (np.array([m.n for m in modes], dtype=np.int64), "resolution", "1")}, [ms])
        fh["kind"].attrs.update(flag_attrs(KINDS))
        fh["limit"].attrs.update(flag_attrs(limits))
        table(fh.create_group("eigenfunctions"),
              {name: (np.array([m.fields[i] for m in modes], dtype=complex).reshape(len(modes), z.size),
                      f"{name}^(z), normalised to max |velocity| = 1", "1") for i, name in enumerate(FIELD_NAMES)},
              [ms, zs])
        rejected = fh.create_group("rejected")
        rs = rejected.create_dataset("eigenvalue", data=np.arange(len(spectrum.rejected)))
        rs.attrs.update({"long_name": "index of a rejected eigenvalue", "units": "1"})
        rs.make_scale("eigenvalue")
        table(rejected, {"sigma": (np.array([m.sigma for m in spectrum.rejected], dtype=complex), "rejected eigenvalue",
                                   SIGMA_UNITS),
                         "error": (np.array([m.error for m in spectrum.rejected]), "|sigma(n) - sigma(n/1.5)|",
                                   SIGMA_UNITS),
                         "kind": (np.array([KINDS.index(m.kind) for m in spectrum.rejected], dtype=np.int8), "kind",
                                  "1"),
                         "n": (np.array([m.n for m in spectrum.rejected], dtype=np.int64), "resolution", "1")}, [rs])
        rejected["kind"].attrs.update(flag_attrs(KINDS))
        fh.attrs["continuum_segment"] = np.array(spectrum.info["continuum"])
        fh.attrs["continuum_curve_real"] = spectrum.continuum.real
        fh.attrs["continuum_curve_imag"] = spectrum.continuum.imag
        base = fh.create_group("baseflow")
        for key, value in flow.profiles(z).items():
            if key != "z":
                base[key] = value
                base[key].attrs.update({"long_name": f"base flow {key}(z)", "units": BASE_UNITS.get(key, "1")})
                base[key].dims[0].attach_scale(zs)
    return image.getvalue()


ATLAS_UNITS = {"h": ("d", "flow thickness (1 % of the maximum density)"), "nubar": ("1", "mean density over [0, h]"),
               "u_slip": ("sqrt(g d)", "slip velocity u0(0)"), "T_wall": ("g d", "temperature at the plane T0(0)"),
               "nu_max": ("1", "maximum density"), "z_nu_max": ("d", "height of the maximum density"),
               "dnu_wall": ("1/d", "density gradient at the plane dnu0/dz(0)")}


def write_atlas(path: str, atlas, profiles: dict | None, params: dict) -> None:
    """One dataset per quantity over the (theta_deg, nu_wall) grid with dimension scales; status as CF flags;
    the existence range, the inverted boundary (over boundary_point, boundary_column) and the figure-3
    profiles (group profiles: over profile and z); parameters and provenance as attributes."""
    from ..flows.atlas import STATUS
    with _atomic(path) as fh:
        set_attrs(fh, provenance({"title": ATLAS_TITLE, **params, **dataclasses.asdict(atlas.material), "rtol": atlas.rtol,
                               **{k: v for k, v in atlas.summary().items() if k != "inverted_boundary"}}))

        def scale(group, name, values, units, long_name):
            ds = group.create_dataset(name, data=np.asarray(values))
            ds.attrs.update({"units": units, "long_name": long_name})
            ds.make_scale(name)
            return ds

        theta = scale(fh, "theta_deg", atlas.grid.theta_deg, "degree", "inclination")
        nu = scale(fh, "nu_wall", atlas.grid.nu_wall, "1", "density at the plane nu0(0)")
        data = {"status": (atlas.status.astype(np.int8), "1", "steady flow found (flow) or why not"),
                "inverted": (atlas.inverted.astype(np.int8), "1", "density profile inverted (1) or not (0)"),
                **{name: (value, *ATLAS_UNITS[name]) for name, value in atlas.table.items()}}
        for name, (value, units, long_name) in data.items():
            ds = fh.create_dataset(name, data=value)
            ds.attrs.update({"units": units, "long_name": long_name})
            ds.dims[0].attach_scale(theta)
            ds.dims[1].attach_scale(nu)
        fh["status"].attrs.update(flag_attrs(STATUS))
        boundary = np.array(atlas.boundary or [], float).reshape(-1, 4)
        point = scale(fh, "boundary_point", np.arange(boundary.shape[0]), "1", "point of the inverted boundary")
        column = scale(fh, "boundary_column", np.arange(4), "1", "0: theta_deg, 1: nu_wall, 2: h, 3: nubar")
        ds = fh.create_dataset("inverted_boundary", data=boundary)
        ds.attrs.update({"units": "degree, 1, d, 1 by column", "long_name": "boundary of inverted density profiles",
                         "columns": json.dumps(["theta_deg", "nu_wall", "h", "nubar"])})
        ds.dims[0].attach_scale(point)
        ds.dims[1].attach_scale(column)
        fh.attrs["failures"] = json.dumps(finite(atlas.failures))
        if profiles is not None:
            g = fh.create_group("profiles")
            g.attrs.update({"theta_deg": profiles["theta_deg"], "long_name": "figure-3 profiles at one angle"})
            z = scale(g, "z", profiles["z"], "d", "height above the plane")
            index = scale(g, "profile", np.arange(len(profiles["h"])), "1", "profile index")
            for key, units, long_name in (("nu_wall", "1", "density at the plane"), ("h", "d", "flow thickness"),
                                          ("nubar", "1", "mean density")):
                ds = g.create_dataset(f"profile_{key}", data=profiles[key])
                ds.attrs.update({"units": units, "long_name": long_name})
                ds.dims[0].attach_scale(index)
            for key in ("nu0", "u0", "T0"):
                ds = g.create_dataset(key, data=profiles[key])
                ds.attrs.update({"units": BASE_UNITS[key], "long_name": f"base flow {key}(z)"})
                ds.dims[0].attach_scale(index)
                ds.dims[1].attach_scale(z)


def write_mode(path: str, mode, params: dict) -> None:
    """The mode file (:func:`mode_dataset`), written atomically."""
    atomic_write(path, netcdf_image(mode_dataset(mode, params)))


def mode_dataset(mode, params: dict):
    """One mode (eigenmode.Eigenmode) as the Dataset of a netCDF4-style HDF5 file that xarray opens directly: the
    normalised eigenfunctions over z, the perturbed fields over (t, y, z_flow), mu and the free surface over
    (t, y), the base flow, the mechanism shares over `mechanism`, the spectrum it was picked from over
    `eigenvalue`, the statements (JSON) and provenance."""
    from ..stability.perturbation import AMPLITUDE, SURFACE_LEVEL
    from ..stability.spectrum import FIELD_NAMES, KINDS
    flow, problem, m = mode.problem.baseflow, mode.problem, mode.mode
    length = {"units": "d"}
    coords = {"z": ("z", mode.z, {**length, "long_name": "height above the plane (the grid)"}),
              "z_flow": ("z_flow", mode.z_flow, {**length, "long_name": "height above the plane, z <= 2 h"}),
              "y": ("y", mode.y, {**length, "long_name": "transverse coordinate"}),
              "t": ("t", mode.t, {"units": "sqrt(d/g)", "long_name": "time (one period, or one e-folding time "
                                                                     "of a stationary mode)"}),
              "mechanism": ("mechanism", np.array(list(mode.split.shares), dtype=object),
                            {"long_name": "physical term of the linearised equations (docs/mechanisms.md)"})}
    data = {}
    for i, name in enumerate(FIELD_NAMES):
        data[f"{name}_hat"] = (("z",), mode.X[i], {"units": "1", "long_name": f"eigenfunction {name}^(z), "
                                                   "max |w^| = 1, w^ real positive there"})
        data[f"{name}1"] = (("t", "y", "z_flow"), mode.fields[i],
                            {"units": "1", "long_name": f"perturbation Re[{name}^(z) exp(sigma t + i k y)]"})
    for key, value in flow.profiles(mode.z).items():
        if key != "z":
            data[f"base_{key}"] = (("z",), value, {"units": BASE_UNITS.get(key, "1"), "long_name": f"base flow {key}(z)"})
    sigma_units = {"units": SIGMA_UNITS}
    share = np.array(list(mode.split.shares.values()), dtype=complex)
    data.update({
        "sigma": ((), complex(m.sigma), {**sigma_units, "long_name": "growth rate + i frequency, Im >= 0"}),
        "sigma_error": ((), m.error, {**sigma_units, "long_name": "|sigma(n) - sigma(n/1.5)|"}),
        "mu": (("t", "y"), mode.mu, {**length, "long_name": "depth-integrated density perturbation"}),
        "free_surface": (("t", "y"), mode.surface, {**length, "long_name": f"height where nu0 + eps nu1 = "
                                                    f"{SURFACE_LEVEL:g} max nu0"}),
        "share": (("mechanism",), share, {**sigma_units, "long_name": "share of sigma: y^H A_t x / y^H B x"}),
        "spectrum_sigma": (("eigenvalue",), np.array([s.sigma for s in mode.spectrum.modes + mode.spectrum.rejected],
                                                     dtype=complex), {**sigma_units, "long_name": "eigenvalues met"}),
        "spectrum_kind": (("eigenvalue",), np.array([KINDS.index(s.kind) for s in mode.spectrum.modes
                                                     + mode.spectrum.rejected], dtype=np.int8),
                          {"long_name": "kind", **flag_attrs(KINDS)})})
    info = {"k": problem.k, "which": mode.which, "n": m.n, "kind": m.kind, "eps": mode.eps,
            "eps_rule": f"max |eps nu1| = {AMPLITUDE:g} max nu0", "surface0": mode.surface0,
            "drift_velocity": mode.statements["drift_velocity"], "shares_closure": mode.split.closure,
            "sigma_left": [mode.split.pair.sigma_left.real, mode.split.pair.sigma_left.imag],
            "continuum_segment": mode.spectrum.info["continuum"],
            "continuum_curve_real": mode.spectrum.continuum.real.tolist(),
            "continuum_curve_imag": mode.spectrum.continuum.imag.tolist(),
            **dataclasses.asdict(flow.material), **flow.summary(),
            **{f"solver_{k}": v for k, v in mode.spectrum.info.items()}, **params}
    return _dataset(data, coords, {**_attrs(MODE_TITLE, info), "statements": json.dumps(finite(mode.statements))})


def _dataset(data: dict, coords: dict, attrs: dict):
    """An xarray Dataset of {name: (dims, values, attrs)} variables and coordinates, made CF-complete."""
    import xarray as xr
    return xr.Dataset({k: xr.Variable(*v) for k, v in cf_variables(data).items()},
                      coords={k: xr.Variable(*v) for k, v in cf_variables(coords).items()}, attrs=attrs)


def _attrs(title: str, info: dict) -> dict:
    """File attributes: the title, provenance and `info`, dicts, lists, tuples and None as JSON."""
    return {"title": title, **{k: (json.dumps(finite(v)) if isinstance(v, (dict, list, tuple)) or v is None else v)
                               for k, v in provenance(info).items()}}


def write_dispersion(path: str, relation, flow, params: dict) -> None:
    """The dispersion file (:func:`dispersion_dataset`), written atomically."""
    atomic_write(path, netcdf_image(dispersion_dataset(relation, flow, params)))


def dispersion_dataset(relation, flow, params: dict):
    """A dispersion relation (studies.dispersion.Dispersion of `flow`) with the variables of a sweep file's flow:
    sigma (complex), error, kind (CF flags, -1: no mode) and n over (k, mode); the most dangerous mode
    (k_max, growth_max, frequency_max, error_max, kind_max, at_edge_max); the flow, material, settings and
    provenance as attributes."""
    from ..stability.spectrum import KINDS
    from ..studies.dispersion import codes
    best, attrs, full = relation.most_dangerous, relation_attrs(KINDS), ("k", "mode")
    values = {"sigma": (full, relation.sigma), "error": (full, relation.error), "kind": (full, codes(relation.kind)),
              "n": (full, relation.n), "k_max": ((), best["k"]), "growth_max": ((), best["re"]),
              "frequency_max": ((), best["im"]), "error_max": ((), best["error"]),
              "kind_max": ((), codes(best["kind"])), "at_edge_max": ((), np.int8(best["at_edge"]))}
    data = {name: (dims, value, attrs[name]) for name, (dims, value) in values.items()}
    coords = {"k": ("k", relation.k, {"units": "1/d", "long_name": "transverse wavenumber"}),
              "mode": ("mode", np.arange(relation.sigma.shape[1]), {"long_name": "mode index, rightmost first"})}
    return _dataset(data, coords, _attrs(DISPERSION_TITLE, {**dataclasses.asdict(flow.material), **flow.summary(),
                                                            **relation.info, **params}))


def write_channel(path: str, result, params: dict) -> None:
    """The channel file (:func:`channel_dataset`), written atomically."""
    atomic_write(path, netcdf_image(channel_dataset(result, params)))


def channel_dataset(result, params: dict):
    """A channel's modes (stability.channel.ChannelSpectrum): eigenvalues, error and kind (CF flags) over `mode`,
    the eigenfunctions NAME_hat over (mode, y, z), the base flow over z; the width, sidewalls, kx, the two
    resolutions (sizes, memory), material, flow, `params` and provenance as attributes."""
    from ..stability.channel import KINDS
    from ..stability.spectrum import FIELD_NAMES
    modes, flow, problem = result.modes, result.problem.baseflow, result.problem
    sigma_units = {"units": SIGMA_UNITS}
    coords = {"mode": ("mode", np.arange(len(modes)), {"long_name": "mode index, nearest the target first"}),
              "y": ("y", result.y, {"units": "d", "long_name": "transverse coordinate, sidewalls at 0 and width"}),
              "z": ("z", result.z, {"units": "d", "long_name": "height above the plane (the grid)"})}
    data = {"eigenvalues": (("mode",), np.array([m.sigma for m in modes], dtype=complex),
                            {**sigma_units, "long_name": "sigma: growth rate + i frequency"}),
            "eigenvalue_error": (("mode",), np.array([m.error for m in modes]),
                                 {**sigma_units, "long_name": "|sigma(n_y, n_z) - sigma(n_y / 1.5, n_z / 1.5)|"}),
            "kind": (("mode",), np.array([KINDS.index(m.kind) for m in modes], dtype=np.int8),
                     {"long_name": "mode kind", **flag_attrs(KINDS)})}
    shape = (len(modes), result.y.size, result.z.size)
    for i, name in enumerate(FIELD_NAMES):
        values = np.array([m.fields[i] for m in modes], dtype=complex).reshape(shape)
        data[f"{name}_hat"] = (("mode", "y", "z"), values,
                               {"units": "1", "long_name": f"eigenfunction {name}^(y, z), max |velocity| = 1"})
    for key, value in flow.profiles(result.z).items():
        if key != "z":
            data[f"base_{key}"] = (("z",), value, {"units": BASE_UNITS.get(key, "1"), "long_name": f"base flow {key}(z)"})
    info = {"width": problem.width, "sidewalls": problem.sidewalls, "kx": problem.kx, "resolutions": result.infos,
            **dataclasses.asdict(flow.material), **flow.summary(), **params}
    return _dataset(data, coords, _attrs(CHANNEL_TITLE, info))


def critical_dataset(result, params: dict):
    """A critical search (studies.critical.Critical): its flows over `point` (nubar, theta_deg, nu_wall, k, growth
    max_k Re sigma, frequency, kind, at_edge) and its marginal points over `crossing` (marginal_nubar,
    marginal_theta_deg, marginal_nu_wall, marginal_k_c, marginal_lambda_c, marginal_sigma_im, marginal_kind as
    CF flags of MARGIN_KINDS); h, verdict, domain, skipped, jumps and provenance as attributes."""
    from ..studies.margin import MARGIN_KINDS
    summary = result.summary()
    scan, marginal = summary["scan"], summary["marginal"]
    units = {"nubar": "1", "theta_deg": "degree", "nu_wall": "1", "k": "1/d", "re": SIGMA_UNITS, "im": SIGMA_UNITS}
    names = {"re": "growth", "im": "frequency"}
    data = {names.get(key, key): (("point",), np.array([p[key] for p in scan], float),
                                  {"units": unit, "long_name": f"{key} of the scanned flow (re: max_k Re sigma)"})
            for key, unit in units.items()}
    data["kind"] = (("point",), np.array([str(p["kind"]) for p in scan], dtype=object), {"long_name": "mode kind"})
    data["at_edge"] = (("point",), np.array([p["at_edge"] for p in scan], dtype=np.int8),
                       {"long_name": "maximum at an end of the k range (1) or inside (0)"})
    for key, unit in (("nubar", "1"), ("theta_deg", "degree"), ("nu_wall", "1"), ("k_c", "1/d"), ("lambda_c", "d"),
                      ("sigma_im", SIGMA_UNITS)):
        data[f"marginal_{key}"] = (("crossing",), np.array([m[key] for m in marginal], float),
                                   {"units": unit, "long_name": f"{key} of the marginal point"})
    data["marginal_kind"] = (("crossing",), np.array([MARGIN_KINDS.index(m["kind"]) for m in marginal], np.int8),
                             {"long_name": "kind of the marginal mode", **flag_attrs(MARGIN_KINDS)})
    info = {k: v for k, v in summary.items() if k not in ("scan", "marginal")}
    return _dataset(data, {}, _attrs(CRITICAL_TITLE, {**info, **params}))
