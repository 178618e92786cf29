"""The netCDF/HDF5 file of a sweep job (README, "HDF5 result"), assembled from its journaled task records
(granslepc.jobs.runner): the flows' spectra and most dangerous modes, their channels' modes, the critical searches'
marginal points, the onsets and the marginal curves, each task's status with its message."""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from ..files import atomic_write
from ..io.netcdf import (SIGMA_UNITS, SWEEP_TITLE, cf_variables, flag_attrs, netcdf_image, onset_key,
                         provenance, relation_attrs)
from ..studies.margin import MARGIN_KINDS
from ..studies.onset import VERDICTS
from .spec import STATUS


def write_sweep(path: str, job, records: dict, params: dict) -> None:
    """A sweep's results as one netCDF4-style HDF5 file that xarray opens directly
    (``xarray.open_dataset(path, engine="h5netcdf")``): sigma (complex), error, kind and n over the flow grid
    (h, nubar or theta, nu_wall), k and mode; the flows, the most dangerous modes, per-task status and
    message; the channels' modes over (flow grid, width, channel_mode); the critical searches over h_critical (and
    crossing); the job file, versions and parameters as
    attributes. Written atomically (temporary name, then rename)."""
    import xarray as xr
    from ..stability.spectrum import KINDS
    data, coords = {}, {}
    attrs = {"title": SWEEP_TITLE, "job_toml": job.text,
             "task_seconds": json.dumps({str(i): r.get("seconds") for i, r in sorted(records.items())}), "status_codes": " ".join(s.replace(" ", "_") for s in STATUS),
             "conventions_note": "sigma: growth rate + i frequency of exp(sigma t + i k y); Im >= 0 (the conjugate "
                                 "is the mirror mode)",
             **{k: (json.dumps(v) if isinstance(v, (dict, list, tuple)) or v is None else v)
                for k, v in provenance({**params, **dataclasses.asdict(job.material),
                                        **dataclasses.asdict(job.settings),
                                        **dataclasses.asdict(job.problem)}).items()}}
    flow_tasks = [t for t in job.tasks if t.kind == "flow"]
    if job.grid is not None:
        (a, xs), (b, ys) = job.grid
        dims = (a, b)
        shape = (len(xs), len(ys))
        coords.update({a: (a, xs, _flow_attrs(a)), b: (b, ys, _flow_attrs(b))})
        _flow_values(data, dims, shape, job.tasks, records)
    if job.k is not None:   # the flows' dispersion relations ([modes])
        coords.update({"k": ("k", job.k, {"units": "1/d", "long_name": "transverse wavenumber"}),
                       "mode": ("mode", np.arange(job.nev), {"long_name": "mode index, rightmost first"})})
        # oblique jobs: a kx axis before k (modes exp(sigma t + i kx x + i k y))
        axes, per_flow = (("k", "mode"), (len(job.k), job.nev)) if job.kx is None else \
            (("kx", "k", "mode"), (len(job.kx), len(job.k), job.nev))
        if job.kx is not None:
            coords["kx"] = ("kx", job.kx, {"units": "1/d", "long_name": "streamwise wavenumber"})
        sigma = np.full(shape + per_flow, np.nan + 1j * np.nan)
        error = np.full(shape + per_flow, np.nan)
        kind = np.full(shape + per_flow, -1, dtype=np.int8)
        n = np.zeros(shape + per_flow, dtype=np.int32)
        best = {name: np.full(shape, np.nan) for name in ("kx_max", "k_max", "growth_max", "frequency_max",
                                                          "k_max_transverse", "growth_max_transverse",
                                                          "frequency_max_transverse", "error_max")}
        kind_max, edge_max = np.full(shape, -1, dtype=np.int8), np.full(shape, -1, dtype=np.int8)
        for t in flow_tasks:
            at = tuple(t.params["at"])
            r = records.get(t.index, {})
            if "sigma" in r:
                pairs = np.array(r["sigma"], dtype=float).reshape(per_flow + (2,))
                sigma[at] = pairs[..., 0] + 1j * pairs[..., 1]
                error[at] = np.array([np.nan if v is None else v for v in r["error"]]).reshape(per_flow)
                kind[at] = np.array(r["mode_kind"]).reshape(per_flow)
                n[at] = np.array(r["n"]).reshape(per_flow)
                md = r["most_dangerous"]
                best["error_max"][at] = np.nan if md.get("error") is None else md["error"]
                kind_max[at] = KINDS.index(md["kind"]) if md.get("kind") in KINDS else -1
                edge_max[at] = int(bool(md["at_edge"])) if "at_edge" in md else -1
                for key, name in (("kx", "kx_max"), ("k", "k_max"), ("re", "growth_max"), ("im", "frequency_max")):
                    best[name][at] = np.nan if md.get(key, 0.0) is None else md.get(key, 0.0)
                    if key != "kx" and md.get("transverse"):   # oblique jobs: the kx = 0 optimum beside it
                        value = md["transverse"].get(key)
                        best[f"{name}_transverse"][at] = np.nan if value is None else value
        full, declared = dims + axes, relation_attrs(KINDS)
        for name, values in (("sigma", sigma), ("error", error), ("kind", kind), ("n", n)):
            data[name] = (full, values, declared[name])
        _status_variables(data, "", dims, shape, flow_tasks, records)
        if job.kx is not None:
            data["kx_max"] = (dims, best["kx_max"], {"units": "1/d", "long_name": "kx of the most dangerous mode"})
        for name in ("k_max", "growth_max", "frequency_max", "error_max"):
            data[name] = (dims, best[name], declared[name])
        data["kind_max"] = (dims, kind_max, declared["kind_max"])
        data["at_edge_max"] = (dims, edge_max, declared["at_edge_max"])
        if job.kx is not None:
            for name, units, long_name in (("k_max", "1/d", "k of the most dangerous transverse mode"),
                                           ("growth_max", SIGMA_UNITS, "max Re sigma over k at kx = 0"),
                                           ("frequency_max", SIGMA_UNITS,
                                            "Im sigma of the most dangerous transverse mode")):
                data[f"{name}_transverse"] = (dims, best[f"{name}_transverse"], {"units": units,
                                                                                 "long_name": long_name})
    channel_tasks = [t for t in job.tasks if t.kind == "channel"]
    if channel_tasks:
        _channels(data, coords, job, channel_tasks, records)
    crit_tasks = [t for t in job.tasks if t.kind == "critical"]
    if crit_tasks:
        hs = np.array([t.params["h"] for t in crit_tasks])
        crossings = max([len((records.get(t.index) or {}).get("marginal") or []) for t in crit_tasks] + [1])
        coords["h_critical"] = ("h_critical", hs, {"units": "d", "long_name": "thickness of the critical search"})
        coords["crossing"] = ("crossing", np.arange(crossings), {"long_name": "marginal point index, by nubar"})
        fields = {"nubar": ("1", "marginal mean density"), "theta_deg": ("degree", "marginal inclination"),
                  "nu_wall": ("1", "marginal wall density"), "k_c": ("1/d", "critical wavenumber"),
                  "lambda_c": ("d", "critical wavelength 2 pi / k_c"),
                  "sigma_im": (SIGMA_UNITS, "frequency of the marginal mode")}
        values = {name: np.full((hs.size, crossings), np.nan) for name in fields}
        stationary = np.full((hs.size, crossings), -1, dtype=np.int8)
        stable_below = np.full((hs.size, crossings), -1, dtype=np.int8)
        verdict = np.full(hs.size, "missing", dtype=object)
        for i, t in enumerate(crit_tasks):
            r = records.get(t.index)
            if r is None:
                continue
            verdict[i] = r.get("verdict", r["status"])
            for j, m in enumerate(r.get("marginal") or []):
                for name in fields:
                    values[name][i, j] = m[name]
                stationary[i, j] = MARGIN_KINDS.index(m["kind"])
                stable_below[i, j] = m["stable_side"] == "below"
        for name, (unit, long_name) in fields.items():
            data[f"marginal_{name}"] = (("h_critical", "crossing"), values[name], {"units": unit, "long_name": long_name})
        data["marginal_stationary"] = (("h_critical", "crossing"), stationary,
                                       {"long_name": "marginal mode stationary (1), propagating (0) or merging "
                                                     "into the continuum at sigma -> 0 (2); -1: none",
                                        **flag_attrs(MARGIN_KINDS, "none")})
        data["marginal_stable_below"] = (("h_critical", "crossing"), stable_below,
                                         {"long_name": "flows stable below (1) or above (0) the marginal nubar; -1: none",
                                          **flag_attrs(("stable_above", "stable_below"), "none")})
        data["verdict"] = (("h_critical",), verdict.astype(str),
                           {"long_name": "marginal | stable | unstable | jump | no steady flow | no physical mode"})
        _status_variables(data, "critical_", ("h_critical",), hs.shape, crit_tasks, records)
        data["critical_scan"] = ((), json.dumps({str(t.params["h"]): (records.get(t.index) or {}).get("scan")
                                                 for t in crit_tasks}), {"long_name": "every flow evaluated (JSON)"})
        data["critical_through"] = ((), json.dumps({str(t.params["h"]): [m.get("through") for m in
                                                                         (records.get(t.index) or {}).get("marginal")
                                                                         or []] for t in crit_tasks}),
                                    {"long_name": "per margin of kind continuum (or found through a jump): the "
                                                  "mode followed through the jump (JSON)"})
        data["critical_jumps"] = ((), json.dumps({str(t.params["h"]): (records.get(t.index) or {}).get("jumps")
                                                  for t in crit_tasks}),
                                  {"long_name": "sign changes of max_k Re sigma that are jumps between mode branches "
                                                "(no marginal point; JSON)"})
    onset_tasks = [t for t in job.tasks if t.kind == "onset"]
    if onset_tasks:
        _onsets(data, coords, job, onset_tasks, records)
        if job.onset_grid:
            attrs["varied_material_fields"] = " ".join(name for name, _ in job.onset_grid)
    follow_tasks = [t for t in job.tasks if t.kind == "follow"]
    if follow_tasks:
        _curves(data, coords, job, follow_tasks, records)
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in cf_variables(data).items()},
                    coords={k: xr.Variable(*v) for k, v in cf_variables(coords).items()}, attrs=attrs)
    atomic_write(path, netcdf_image(ds))


FLOW_VALUES = {"theta_deg": ("theta_deg", "degree"), "nu_wall": ("nu_wall_value", "1"), "h": ("h_value", "d"),
               "nubar": ("nubar_value", "1")}   # a record's flow key: (variable, units)


def _flow_values(data, dims, shape, tasks, records):
    """The base flow of each point of the [flows] grid (theta_deg, nu_wall_value, h_value, nubar_value), from
    the records of its tasks (its relation's or its channels')."""
    values = {name: np.full(shape, np.nan) for name, _ in FLOW_VALUES.values()}
    for t in tasks:
        flow = (records.get(t.index) or {}).get("flow") if t.kind in ("flow", "channel") else None
        if flow is not None:
            for key, (name, _) in FLOW_VALUES.items():
                values[name][tuple(t.params["at"][:2])] = flow[key]
    for key, (name, units) in FLOW_VALUES.items():
        data[name] = (dims, values[name], {"units": units, "long_name": f"base flow {key}"})


def _channels(data, coords, job, tasks, records):
    """The [channel] tasks over (the flow grid, width, channel_mode): channel_sigma (complex, nearest [channel]
    near first), its error and kind, each task's status and message, the resolutions' sizes (JSON)."""
    from ..stability.channel import KINDS
    c = job.channel
    dims = tuple(name for name, _ in job.grid) + ("width",)
    shape = tuple(len(values) for _, values in job.grid) + (len(c.width),)
    coords["width"] = ("width", np.array(c.width), {"units": "d", "long_name": "channel width W"})
    coords["channel_mode"] = ("channel_mode", np.arange(c.nev), {"long_name": "channel mode index, nearest the "
                                                                              "target first"})
    sigma = np.full(shape + (c.nev,), np.nan + 1j * np.nan)
    error = np.full(shape + (c.nev,), np.nan)
    kind = np.full(shape + (c.nev,), -1, dtype=np.int8)
    sizes = {}
    for t in tasks:
        r, at = records.get(t.index) or {}, tuple(t.params["at"])
        if "sigma" in r:
            m = len(r["sigma"])
            pairs = np.array(r["sigma"], dtype=float).reshape(m, 2)
            sigma[at][:m] = pairs[:, 0] + 1j * pairs[:, 1]
            error[at][:m] = [np.nan if v is None else v for v in r["error"]]
            kind[at][:m] = r["mode_kind"]
            sizes[" ".join(f"{v:g}" for v in (*(t.params[name] for name in dims[:2]), t.params["width"]))] = \
                r["resolutions"]
    modes = dims + ("channel_mode",)
    data["channel_sigma"] = (modes, sigma, {"units": SIGMA_UNITS, "long_name": "eigenvalue of the channel's mode "
                                                                             "exp(sigma t + i kx x)"})
    data["channel_error"] = (modes, error, {"units": SIGMA_UNITS, "long_name": "|sigma - the nearest eigenvalue at "
                                                                             "the coarser resolution|"})
    data["channel_kind"] = (modes, kind, {"long_name": "mode kind; -1: none", **flag_attrs(KINDS, "none")})
    _status_variables(data, "channel_", dims, shape, tasks, records)
    data["channel_resolutions"] = ((), json.dumps(sizes), {"long_name": "per flow and width ('x y W'): the two "
                                                                         "resolutions' sizes and memory (JSON)"})
    for key in ("kx", "n_y", "n_z", "sigma_tol", "sidewalls"):
        data[f"channel_{key}"] = ((), getattr(c, key), {"long_name": f"[channel] {key}"})


CURVE_FIELDS = {"nubar": ("1", "marginal mean density"), "theta_deg": ("degree", "marginal inclination"),
                "nu_wall": ("1", "marginal wall density"), "k_c": ("1/d", "critical wavenumber"),
                "lambda_c": ("d", "critical wavelength 2 pi / k_c"),
                "sigma_im": (SIGMA_UNITS, "frequency of the marginal mode")}


def _curves(data, coords, job, tasks, records):
    """The [marginal] branches (marginal_curve.follow) over (margin, h_curve): h_curve holds the job's h and every
    h a branch reached (its halved steps included); NaN where a branch did not reach an h."""
    reached = [r for t in tasks for r in (records.get(t.index) or {}).get("curve", []) if "lost" not in r]
    hs = np.array(sorted(set(job.marginal_h) | {s["h"] for s in job.marginal_starts} | {r["h"] for r in reached}))
    shape = (len(job.marginal_starts), hs.size)
    coords["margin"] = ("margin", np.arange(shape[0]), {"long_name": "index of the [marginal] start"})
    coords["h_curve"] = ("h_curve", hs, {"units": "d", "long_name": "thickness along the marginal curve"})
    coords["direction"] = ("direction", np.array(["up", "down"]), {"long_name": "followed towards larger or "
                                                                                "smaller h"})
    values = {name: np.full(shape, np.nan) for name in CURVE_FIELDS}
    stationary = np.full(shape, -1, dtype=np.int8)
    evaluations = np.zeros(shape, dtype=np.int32)
    overtaken = {key: np.full(shape, np.nan) for key in ("k", "re", "im")}   # NaN: not checked or none
    status, message = _statuses(tasks, records, (shape[0], 2))
    present = {tuple(t.params["at"]) for t in tasks}
    for at in np.ndindex(shape[0], 2):
        if at not in present:
            message[at] = "no task: no h of the list on that side of the start"
    lost_h = np.full((shape[0], 2), np.nan)
    for t in tasks:
        i, j = t.params["at"]
        for r in (records.get(t.index) or {}).get("curve", []):
            if "lost" in r:
                lost_h[i, j] = r["h"]
                continue
            at = (i, int(np.searchsorted(hs, r["h"])))
            for name in CURVE_FIELDS:
                values[name][at] = r[name]
            stationary[at] = r["kind"] == "stationary"
            evaluations[at] = r["evaluations"]
            for key in overtaken:
                overtaken[key][at] = (r.get("overtaken") or {}).get(key, np.nan)
    dims = ("margin", "h_curve")
    for name, (unit, long_name) in CURVE_FIELDS.items():
        data[f"curve_{name}"] = (dims, values[name], {"units": unit, "long_name": long_name})
    data["curve_stationary"] = (dims, stationary, {"long_name": "marginal mode stationary (1) or propagating (0); "
                                                                "-1: not reached",
                                                   **flag_attrs(("propagating", "stationary"), "none")})
    data["curve_evaluations"] = (dims, evaluations, {"units": "1", "long_name": "flows evaluated for the secant "
                                                                                "in nubar (0: not reached)"})
    for key, unit, long_name in (("k", "1/d", "wavenumber"), ("re", SIGMA_UNITS, "growth rate"),
                                 ("im", SIGMA_UNITS, "frequency")):
        data[f"curve_overtaken_{key}"] = (dims, overtaken[key], {"units": unit, "long_name": (
            f"{long_name} of another mode unstable at the margin's flow ([marginal] check; NaN: none or not "
            "checked)")})
    data["curve_checked"] = ((), np.int8(job.marginal_check), {"long_name": "1: each margin checked for other "
                                                                           "unstable modes ([marginal] check)"})
    for key, unit in (("h", "d"), ("nubar", "1"), ("k_c", "1/d")):
        data[f"curve_start_{key}"] = (("margin",), np.array([s[key] for s in job.marginal_starts]),
                                      {"units": unit, "long_name": f"{key} of the start (an approximate margin)"})
    data["curve_lost_h"] = (("margin", "direction"), lost_h, {"units": "d", "long_name": "thickness where the "
                                                                                        "continuation was lost (NaN: "
                                                                                        "not lost)"})
    data["curve_status"] = (("margin", "direction"), status, {"long_name": "task status (-1: not run or no task)",
                                                              **flag_attrs(STATUS, "missing")})
    data["curve_message"] = (("margin", "direction"), message.astype(str), {"long_name": "why the branch stopped"})


ONSET_FIELDS = {"theta_deg": ("degree", "onset: smallest inclination of an unstable steady flow"),
                "nubar": ("1", "mean density of the onset's flow"), "nu_wall": ("1", "wall density of the onset's flow"),
                "k_c": ("1/d", "wavenumber of the onset's mode"), "lambda_c": ("d", "its wavelength 2 pi / k_c"),
                "lambda_c_over_h": ("1", "its wavelength over h"), "sigma_im": (SIGMA_UNITS, "its frequency"),
                "growth": (SIGMA_UNITS, "its growth rate (0 at a margin)")}


SEARCH_KEYS = ("margins", "domain", "searched", "skipped", "steady_theta_deg")   # onset_search's, per task


def _onsets(data, coords, job, tasks, records):
    """The [onset] tasks (studies.onset) over h_onset, after one dimension per field of [onset.materials] (named
    after it, its values the coordinate): the onset's flow and mode, its kind and verdict, the margins and searched
    parts of the line (JSON, keyed by h, or by the material's fields and h)."""
    hs = np.array(job.onset[0])
    dims = tuple(name for name, _ in job.onset_grid) + ("h_onset",)
    shape = tuple(len(values) for _, values in job.onset_grid) + (hs.size,)
    for name, values in job.onset_grid:
        coords[name] = (name, np.array(values), {"long_name": f"material {name} of the onset ([onset.materials])"})
    coords["h_onset"] = ("h_onset", hs, {"units": "d", "long_name": "thickness of the onset search"})
    rows = {tuple(t.params["at"]): (records.get(t.index) or {}).get("onset") or {} for t in tasks}
    for name, (unit, long_name) in ONSET_FIELDS.items():
        values = np.full(shape, np.nan)
        for at, r in rows.items():
            values[at] = np.nan if r.get(name) is None else r[name]
        data[f"onset_{name}"] = (dims, values, {"units": unit, "long_name": long_name})
    kinds = np.full(shape, -1, np.int8)
    verdicts = np.full(shape, "missing", dtype=object)
    for t in tasks:
        at, r = tuple(t.params["at"]), rows[tuple(t.params["at"])]
        kinds[at] = MARGIN_KINDS.index(r["kind"]) if r.get("kind") in MARGIN_KINDS else -1
        verdicts[at] = r.get("verdict", (records.get(t.index) or {}).get("status", "missing"))
    data["onset_kind"] = (dims, kinds, {"long_name": "the onset's mode propagating (0), stationary (1) or at the "
                                                     "continuum (2); -1: no onset",
                                        **flag_attrs(MARGIN_KINDS, "none")})
    data["onset_verdict"] = (dims, verdicts.astype(str), {"long_name": " | ".join(VERDICTS)})
    _status_variables(data, "onset_", dims, shape, tasks, records)

    def key(task):
        return onset_key(task.params["material"], task.params["h"]) if job.onset_grid else str(task.params["h"])
    data["onset_search"] = ((), json.dumps({key(t): {k: rows[tuple(t.params["at"])].get(k) for k in SEARCH_KEYS}
                                            for t in tasks}),
                            {"long_name": "per h: the margins, domain, searched and skipped parts of the line, the "
                                          "sampled flows' theta range (JSON)"})


def _status_variables(data, prefix: str, dims: tuple, shape: tuple, tasks, records) -> None:
    """PREFIXstatus (CF flags of STATUS, -1: not run) and PREFIXmessage over dims, from the tasks' records."""
    status, message = _statuses(tasks, records, shape)
    data[f"{prefix}status"] = (dims, status, {"long_name": "task status (-1: not run)",
                                              **flag_attrs(STATUS, "missing")})
    data[f"{prefix}message"] = (dims, message.astype(str), {"long_name": "why a task is not done"})


def _statuses(tasks, records, shape):
    """(status code, message) arrays of `shape` at each task's grid position ("at"); -1: never run."""
    status = np.full(shape, -1, dtype=np.int8)
    message = np.full(shape, "missing: not run", dtype=object)
    for t in tasks:
        r = records.get(t.index)
        if r is not None:
            at = tuple(t.params["at"])
            status[at], message[at] = STATUS.index(r["status"]), r.get("message", "")
    return status, message


def _flow_attrs(name):
    return {"h": {"units": "d", "long_name": "flow thickness (1 % of the maximum density)"},
            "nubar": {"units": "1", "long_name": "mean solid fraction over [0, h]"},
            "theta": {"units": "degree", "long_name": "inclination"},
            "nu_wall": {"units": "1", "long_name": "solid fraction at the plane nu0(0)"}}[name]
