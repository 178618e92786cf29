"""Sweep job files (TOML, read with tomllib: data only, no code): what `granslepc sweep JOB.toml` computes.

```toml
[material]            # optional: the paper's defaults (e 0.6, phi 0.05)
e = 0.6
phi = 0.05
closure = "lun-table1"  # physics.closures.CLOSURES (bulk_viscosity = "table1" | "lun" is the former switch)
wall = "johnson-jackson"  # physics.walls.WALLS
[flows]               # a grid of h x nubar, or of theta x nu_wall (degrees, wall density)
h = [10.0, 12.8]
nubar = [0.10, 0.13, 0.16]
[modes]
k = [0.1, 0.2, 0.3]   # or {min = 0.05, max = 0.6, n = 12}
nev = 2
kx = [0.0, 0.05]      # optional: oblique modes (increasing from 0; complex PETSc build, chosen by itself)
[critical]            # optional: marginal points along each thickness (figures 4 and 6)
h = [6.0, 8.0, 12.8]
nubar_window = [0.02, 0.4]
n_scan = 8
[onset]               # optional: the onset (smallest unstable theta over nubar) at each thickness
h = [10.0, 12.0]        # nubar_window, n_scan, nev as [critical]
[onset.materials]     # optional: the onsets over a grid of materials, the Cartesian product of these lists
e = [0.5, 0.6, 0.7]     # (any of MATERIAL_GRID: e, e_w, phi, nu_m, ekt_c, fric_* increasing; g0, closure, wall distinct
closure = ["lun-table1", "garzo-dufty"]   # names), each on top of [material]
[marginal]            # optional: the marginal curve by continuation (marginal_curve.follow) from known margins
start = [{h = 9.0, nubar = 0.1648, k_c = 0.253}]   # approximate margins (e.g. of `granslepc critical`)
h = [8.0, 9.0, 10.0, 12.8, 16.0]                   # followed both ways from each start's h
nev = 2
check = true          # each margin's flow: is another mode (any k h in 0.2-8) unstable there? (+ ~1 relation)
[channel]             # optional: channels of finite width on each flow of [flows] (stability.channel): a W-sweep
width = [15.708, 31.416]   # channel widths in d, or {min, max, n}
near = "0.06+0.07i"   # the nev modes nearest this sigma (required); nev, n_y, n_z, kx, sidewalls, sigma_tol as the
n_y = 16              # channel command's options (defaults: 2, 16, 200, 0, "slip", 1e-6)
[solver]              # optional: the settings of every spectrum (settings.Settings)
n = 400
sigma_tol = 1e-8
grid = "adapted"      # or "malik" (domain.GRIDS)
[mechanism]           # optional: the linearised equations only (section 6.1)
gravity = 1.0
dissipation = 1.0     # 0: the paper's gamma = 0
```
Every value passes the command line's checks of the option of the same name (ranges.RANGES, CHOICES and the
memory estimate of [solver] n), the message naming the section and key; a grid {min, max, n} is checked, n at
most MAX_TASKS, before it is made, and the task count before the tasks are.
A job needs [flows] with [modes] or [channel], [critical], [onset] or [marginal] (any of them together). Every task
is one flow of the grid (its dispersion relation over the k of [modes]; with kx, its map over (kx, k) and the most
dangerous mode over both, granslepc.studies.oblique), one (flow, width) of [channel] (the channel's modes nearest
near at (n_y, n_z), each with its error from a second resolution and its kind; the LU's memory estimate checked
before the job starts, as the channel command's), one thickness of [critical] or of [onset] (studies.onset), or one
branch of [marginal]: a start converged at its h and followed up through the larger h of the list, or down through
the smaller ones (until lost). The material is [material]'s, except for the onsets of [onset.materials]: one task
per (material, h), the materials the product of its lists in the file's order (the last varying fastest), each
[material] with those fields replaced and checked as [material] is (ranges.RANGES, the closure, wall and g0
registries, a closure's own parameter refused where the closure does not read it: the message names the section,
the combination and the range); the product times the h count at most MAX_TASKS, checked before any Material is
made. The onset variables of the file then gain one dimension per field before h_onset, named after it.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib

import numpy as np

from .. import ranges
from ..errors import InputError
from ..physics import closures, walls
from ..physics.model import CLOSURE_FIELDS, RADIAL_DISTRIBUTIONS, Material
from ..settings import Settings
from ..studies import critical
from ..studies.dispersion import Problem

STATUS = ("done", "no steady flow", "not converged", "failed")   # a task record's status (its index in files)

SECTIONS = {"material": {"e", "e_w", "phi", "nu_m", "g0", "closure", "bulk_viscosity", "paper_typos", "wall",
                         *CLOSURE_FIELDS},
            "flows": {"h", "nubar", "theta", "nu_wall"},
            "modes": {"k", "nev", "kx"},
            "critical": {"h", "nubar_window", "n_scan", "nev"},
            "onset": {"h", "nubar_window", "n_scan", "nev", "materials"},
            "marginal": {"start", "h", "nev", "check"},
            "channel": {"width", "near", "nev", "n_y", "n_z", "kx", "sidewalls", "sigma_tol"},
            "solver": {"n", "method", "order", "sigma_tol", "n_max", "scout_n", "grid", "farfield"},
            "mechanism": {"gravity", "dissipation"}}
MAX_TASKS = 100000
COUNT = (1, MAX_TASKS, True, True, True, "points of the grid")   # a ranges.RANGES entry
MATERIAL_NUMBERS = ("e", "e_w", "phi", "nu_m", *CLOSURE_FIELDS)
MATERIAL_NAMES = {"g0": RADIAL_DISTRIBUTIONS, "closure": tuple(closures.CLOSURES), "wall": tuple(walls.WALLS)}
MATERIAL_GRID = MATERIAL_NUMBERS + tuple(MATERIAL_NAMES)   # the fields [onset.materials] may vary


class JobError(InputError):
    """A job file that cannot be run; the message names the key and what is valid."""


@dataclasses.dataclass(frozen=True)
class Task:
    index: int
    kind: str           # "flow", "channel", "critical", "onset" or "follow"
    params: dict        # flow: {"h", "nubar"} or {"theta", "nu_wall"} and its grid position "at"; channel: the
                        # same and "width", "at" (flow position, width index);
                        # critical and onset: {"h"} (an onset of [onset.materials]: and "material", the
                        # varied fields' values);
                        # follow: {"start": {h, nubar, k_c}, "direction": "up" | "down", "h": [...], "at"}


@dataclasses.dataclass(frozen=True)
class ChannelSweep:
    """[channel]: the modes of a channel of each width on each flow of [flows] (stability.channel.solve)."""

    width: tuple
    near: complex
    nev: int
    n_y: int
    n_z: int
    kx: float
    sidewalls: str
    sigma_tol: float


@dataclasses.dataclass(frozen=True)
class Job:
    text: str
    material: Material
    grid: tuple | None          # (("h", values), ("nubar", values)) or (("theta", ...), ("nu_wall", ...))
    k: np.ndarray | None
    nev: int
    critical_h: tuple
    nubar_window: tuple
    n_scan: int
    critical_nev: int
    settings: Settings          # [solver]
    problem: Problem
    kx: np.ndarray | None = None    # streamwise wavenumbers of the flow tasks (None: transverse modes only)
    marginal_starts: tuple = ()     # [marginal] start: ({h, nubar, k_c}, ...)
    marginal_h: tuple = ()          # [marginal] h
    marginal_nev: int = 2
    marginal_check: bool = False
    onset: tuple = ((), critical.NUBAR_WINDOW, critical.N_SCAN, 2)   # [onset] (h, nubar_window, n_scan, nev)
    onset_grid: tuple = ()          # [onset.materials]: ((field, values), ...) in the file's order
    onset_materials: tuple = ()     # the Materials of its product, in task order (the last field fastest)
    channel: ChannelSweep | None = None   # [channel]

    @property
    def complex_modes(self) -> bool:
        """Whether a task solves modes with kx != 0 (oblique, or a channel's): the complex PETSc build."""
        return self.kx is not None or (self.channel is not None and self.channel.kx != 0)

    def material_of(self, task: Task) -> Material:
        """The material of a task: its [onset.materials] combination's, else [material]."""
        if "material" not in task.params:
            return self.material
        shape = tuple(len(values) for _, values in self.onset_grid)
        return self.onset_materials[int(np.ravel_multi_index(task.params["at"][:-1], shape))]

    @property
    def tasks(self) -> list[Task]:
        out = []
        if self.grid is not None:
            (a, xs), (b, ys) = self.grid
            for i, x in enumerate(xs):
                for j, y in enumerate(ys):
                    if self.k is not None:
                        out.append(Task(len(out), "flow", {a: float(x), b: float(y), "at": (i, j)}))
                    for w, width in enumerate(self.channel.width if self.channel else ()):
                        out.append(Task(len(out), "channel", {a: float(x), b: float(y), "width": float(width),
                                                              "at": (i, j, w)}))
        for i, h in enumerate(self.critical_h):
            out.append(Task(len(out), "critical", {"h": float(h), "at": (i,)}))
        if self.onset_grid:
            names = [name for name, _ in self.onset_grid]
            for at in itertools.product(*(range(len(values)) for _, values in self.onset_grid)):
                varied = {name: values[i] for (name, values), i in zip(self.onset_grid, at)}
                for i, h in enumerate(self.onset[0]):
                    out.append(Task(len(out), "onset", {"h": float(h), "material": {n: varied[n] for n in names},
                                                        "at": (*at, i)}))
        else:
            for i, h in enumerate(self.onset[0]):
                out.append(Task(len(out), "onset", {"h": float(h), "at": (i,)}))
        for i, start in enumerate(self.marginal_starts):
            # both branches converge the start first (the same record: deterministic; the down branch gets
            # dG/dnubar from it)
            up = [start["h"]] + [h for h in self.marginal_h if h > start["h"]]
            down = [start["h"]] + [h for h in reversed(self.marginal_h) if h < start["h"]]
            for j, (direction, hs) in enumerate((("up", up), ("down", down))):
                if len(hs) > 1 or direction == "up":
                    out.append(Task(len(out), "follow", {"start": dict(start), "direction": direction, "h": hs,
                                                         "at": (i, j)}))
        return out


def _numbers(section, key, value, spec=None, minimum=1):
    """An increasing list of numbers, each within spec (default ranges.RANGES[key]); a {min, max, n} table:
    evenly spaced, n bounded by MAX_TASKS before anything is allocated."""
    where = f"[{section}] {key}"
    spec = spec or ranges.RANGES[key]
    if isinstance(value, dict):
        unknown = set(value) - {"min", "max", "n"}
        if unknown or not {"min", "max", "n"} <= set(value):
            raise JobError(f"{where} as a table needs exactly min, max and n, got {sorted(value)}")
        _ranged(section, f"{key}.n", value["n"], COUNT)
        lo, hi = (_ranged(section, f"{key}.{e}", value[e], spec) for e in ("min", "max"))
        if not (lo < hi or (value["n"] == 1 and lo == hi)):
            raise JobError(f"{where} needs min < max, got {lo} and {hi}")
        value = np.linspace(lo, hi, value["n"]).tolist()
    if not isinstance(value, list) or not minimum <= len(value) <= MAX_TASKS:
        raise JobError(f"{where} must be a list of {minimum} to {MAX_TASKS} numbers or {{min, max, n}}, got "
                       f"{value!r:.200}")
    values = [float(_ranged(section, key, v, spec)) for v in value]
    if len(set(values)) != len(values) or values != sorted(values):
        raise JobError(f"{where} must be increasing without repeats, got {value!r}")
    return np.array(values)


def _checked(check, *args):
    """check(*args), a ranges function or the like (its value), its InputError as a JobError (the name is the
    section and key)."""
    try:
        return check(*args)
    except InputError as exc:
        raise JobError(str(exc)) from None


def _ranged(section, key, value, spec=None):
    """value within spec (default: the command line's range of the option of the same name, ranges.RANGES)."""
    _checked(ranges.number, f"[{section}] {key}", value, spec or ranges.RANGES[key])
    return value


def _chosen(section, key, value):
    """value one of the command line's choices of the option of the same name (ranges.CHOICES)."""
    _checked(ranges.choice, f"[{section}] {key}", value, ranges.CHOICES[key])
    return value


def parse(text: str) -> Job:
    """The job of a TOML text; JobError naming the section and key of anything invalid."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise JobError(f"the job file is not valid TOML: {exc}") from None
    for section, value in data.items():
        if section not in SECTIONS:
            raise JobError(f"unknown section [{section}]; valid sections: {', '.join(SECTIONS)}")
        if not isinstance(value, dict):
            raise JobError(f"[{section}] must be a table")
        unknown = set(value) - SECTIONS[section]
        if unknown:
            raise JobError(f"unknown key(s) {sorted(unknown)} in [{section}]; valid: {sorted(SECTIONS[section])}")
    mat = dict(data.get("material", {}))
    for key in MATERIAL_NUMBERS:
        if key in mat:
            _ranged("material", key, mat[key])
    if isinstance(mat.get("paper_typos"), list):
        mat["paper_typos"] = tuple(mat["paper_typos"])
    material = _material("[material]", mat)
    grid, k, nev, kx = _flows(data, material)
    critical_h, window, n_scan, critical_nev = _line(data, "critical")
    onset = _line(data, "onset")
    grid_of = _material_grid(data.get("onset", {}).get("materials"))
    starts, marginal_h, marginal_nev, marginal_check = _marginal(data.get("marginal"), material)
    settings, problem = _solver(data)
    channel = _channel(data.get("channel"), grid, settings)
    if grid is None and not critical_h and not onset[0] and not starts:
        raise JobError("the job computes nothing: give [flows] with [modes] or [channel], [critical] or [onset] "
                       "with h, or [marginal]")
    per_flow = (k is not None) + (len(channel.width) if channel else 0)
    count = (len(grid[0][1]) * len(grid[1][1]) * per_flow if grid is not None else 0) + len(critical_h) + \
        math.prod(len(values) for _, values in grid_of) * len(onset[0]) + 2 * len(starts)
    if count > MAX_TASKS:   # before Job.tasks builds them (and the grid its materials)
        raise JobError(f"the job has {count} tasks, more than {MAX_TASKS}: split it")
    return Job(text, material, grid, k, nev, critical_h, window, n_scan, critical_nev,
               settings, problem, kx, starts, marginal_h, marginal_nev, marginal_check, onset, grid_of,
               _grid_materials(mat, grid_of), channel)


def _line(data, section) -> tuple:
    """(h, nubar_window, n_scan, nev) of a [critical] or [onset] section (no h where there is none)."""
    values = data.get(section, {})
    hs = tuple(_numbers(section, "h", values["h"])) if "h" in values else ()
    window = tuple(_numbers(section, "nubar_window", values.get("nubar_window", list(critical.NUBAR_WINDOW)),
                            ranges.WINDOW, minimum=2)) if values else critical.NUBAR_WINDOW
    if len(window) != 2:
        raise JobError(f"[{section}] nubar_window must be [min, max] with 0 <= min < max, got {list(window)}")
    if values and not hs:
        raise JobError(f"[{section}] needs h, a list of thicknesses")
    return (hs, (float(window[0]), float(window[1])), _ranged(section, "n_scan", values.get("n_scan", critical.N_SCAN)),
            _ranged(section, "nev", values.get("nev", 2)))


def _material(where, fields) -> Material:
    """Material(**fields), a bad field a JobError naming `where`."""
    try:
        return Material(**fields)
    except (TypeError, ValueError) as exc:
        raise JobError(f"{where}: {exc}") from None


def _material_grid(section) -> tuple:
    """((field, values), ...) of [onset.materials] (each list checked as the [material] key of the same name: numbers
    within ranges.RANGES and increasing, names of their registry and distinct); () where there is none."""
    if section is None:
        return ()
    where = "[onset.materials]"
    if not isinstance(section, dict) or not section:
        raise JobError(f"{where} must be a table of material fields, each a list of values; fields: "
                       f"{', '.join(MATERIAL_GRID)}")
    unknown = set(section) - set(MATERIAL_GRID)
    if unknown:
        raise JobError(f"unknown key(s) {sorted(unknown)} in {where}; valid: {sorted(MATERIAL_GRID)}")
    out = []
    for name, values in section.items():
        if name in MATERIAL_NUMBERS:
            out.append((name, tuple(float(v) for v in _numbers("onset.materials", name, values))))
            continue
        choices = MATERIAL_NAMES[name]
        if not isinstance(values, list) or not 1 <= len(values) <= len(choices) or len(set(map(str, values))) != \
                len(values):
            raise JobError(f"{where} {name} must be a list of 1 to {len(choices)} distinct names of "
                           f"{', '.join(choices)}, got {values!r:.200}")
        for value in values:
            if value not in choices:
                raise JobError(f"{where} {name} must be among {', '.join(choices)}, got {value!r}")
        out.append((name, tuple(values)))
    return tuple(out)


def _grid_materials(fields: dict, grid_of: tuple) -> tuple:
    """The Materials of the product of grid_of over [material]'s fields, in task order; JobError naming the
    combination where one is not a material (a closure's own parameter with a closure that does not read it, a
    bulk_viscosity that disagrees with the closure)."""
    out = []
    for combination in itertools.product(*(values for _, values in grid_of)):
        varied = dict(zip((name for name, _ in grid_of), combination))
        out.append(_material(f"[onset.materials] {', '.join(f'{k} = {v!r}' for k, v in varied.items())}",
                             {**fields, **varied}))
    return tuple(out)


def _marginal(section, material):
    """([marginal] start as ({h, nubar, k_c}, ...), its h, nev, check); empty where there is no such section."""
    if section is None:
        return (), (), 2, False
    if "start" not in section or "h" not in section:
        raise JobError("[marginal] needs start (a list of {h, nubar, k_c}) and h (a list of thicknesses)")
    starts = section["start"]
    if not isinstance(starts, list) or not starts:
        raise JobError(f"[marginal] start must be a non-empty list of {{h, nubar, k_c}} tables, got {starts!r}")
    out = []
    for i, start in enumerate(starts):
        if not isinstance(start, dict) or set(start) != {"h", "nubar", "k_c"}:
            raise JobError(f"[marginal] start[{i}] must be a table of exactly h, nubar and k_c, got {start!r}")
        point = {key: float(_ranged("marginal", f"start[{i}].{key}", start[key], ranges.RANGES[spec]))
                 for key, spec in (("h", "h"), ("nubar", "nubar"), ("k_c", "k"))}
        if not point["nubar"] < material.nu_m:
            raise JobError(f"[marginal] start[{i}].nubar must be < nu_m = {material.nu_m}, got {start!r}")
        out.append(point)
    hs = tuple(float(h) for h in _numbers("marginal", "h", section["h"]))
    check = section.get("check", False)
    if not isinstance(check, bool):
        raise JobError(f"[marginal] check must be true or false, got {check!r}")
    return tuple(out), hs, _ranged("marginal", "nev", section.get("nev", 2)), check


def _flows(data, material):
    """(grid, k, nev, kx) of [flows] and [modes]; k None for a grid of [channel] only."""
    flows, modes = data.get("flows"), data.get("modes")
    if flows is None and modes is None:
        return None, None, 0, None
    if flows is None or (modes is None and "channel" not in data):
        raise JobError("[flows] and [modes] go together: the flows of the grid and the wavenumbers of each "
                       "([flows] with [channel] only: the channels of each flow)")
    keys = set(flows)
    if keys == {"h", "nubar"}:
        h, nubar = _numbers("flows", "h", flows["h"]), _numbers("flows", "nubar", flows["nubar"])
        if nubar.max() >= material.nu_m:
            raise JobError(f"[flows] nubar must be < nu_m = {material.nu_m}, got {nubar.max()}")
        grid = (("h", h), ("nubar", nubar))
    elif keys == {"theta", "nu_wall"}:
        theta, nu_wall = _numbers("flows", "theta", flows["theta"]), _numbers("flows", "nu_wall", flows["nu_wall"])
        if nu_wall.max() >= material.nu_m:
            raise JobError(f"[flows] nu_wall must be < nu_m = {material.nu_m}, got {nu_wall.max()}")
        grid = (("theta", theta), ("nu_wall", nu_wall))
    else:
        raise JobError(f"[flows] needs h and nubar, or theta and nu_wall; got {sorted(keys)}")
    if modes is None:
        return grid, None, 0, None
    if "k" not in modes:
        raise JobError("[modes] needs k: a list of wavenumbers or {min, max, n}")
    k = _numbers("modes", "k", modes["k"])
    nev = _ranged("modes", "nev", modes.get("nev", 2))
    kx = None
    if "kx" in modes:
        kx = _numbers("modes", "kx", modes["kx"], minimum=2)
        if kx[0] != 0:
            raise JobError(f"[modes] kx must start at 0 (the transverse reference), got {kx.tolist()}")
    return grid, k, nev, kx


def _channel(section, grid, settings: Settings) -> ChannelSweep | None:
    """The ChannelSweep of [channel] (None without one), each key checked as the channel command's option, and the
    LU's memory at (n_y, n_z) (ranges.channel_memory, the real build's complex target: the larger)."""
    from ..stability import channel
    if section is None:
        return None
    if grid is None or "width" not in section or "near" not in section:
        raise JobError("[channel] needs [flows] (the flows of the channels), width (a list of widths in d or "
                       "{min, max, n}) and near (the target sigma, e.g. \"0.06+0.07i\")")
    near = _checked(ranges.eigenvalue, "[channel] near", section["near"])
    values = {key: kind(_ranged("channel", key, section.get(key, default), ranges.RANGES[spec]))
              for key, spec, default, kind in (("nev", "nev", channel.NEV, int), ("n_y", "n_y", channel.N_Y, int),
                                               ("n_z", "n", channel.N_Z, int), ("kx", "kx", 0.0, float),
                                               ("sigma_tol", "sigma_tol", channel.SIGMA_TOL, float))}
    _checked(channel.check_n_y, "[channel] n_y", values["n_y"])
    _checked(ranges.channel_memory, values["n_y"], values["n_z"],
             ranges.channel_memory_needed(values["n_y"], values["n_z"], settings.order, settings.method),
             None, " ([channel] n_y, n_z)")
    return ChannelSweep(tuple(_numbers("channel", "width", section["width"]).tolist()), near,
                        sidewalls=_chosen("channel", "sidewalls", section.get("sidewalls", "slip")), **values)


def _solver(data):
    """The Settings of [solver] (checked as Settings checks every field: range, choices, the memory its largest
    resolution needs; the message names the section and key) and the [mechanism] scales."""
    s = dict(data.get("solver", {}))
    farfield = _chosen("solver", "farfield", s.pop("farfield", "exact"))
    try:
        settings = Settings(**s)
    except InputError as exc:
        raise JobError(f"[solver] {exc}") from None
    mech = data.get("mechanism", {})
    scales = {name: float(_ranged("mechanism", name, mech.get(name, 1.0))) for name in ("gravity", "dissipation")}
    return settings, Problem(farfield=farfield, **scales)


def load(path: str) -> Job:
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except OSError as exc:
        raise JobError(f"cannot read the job file {path!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise JobError(f"the job file {path!r} is not UTF-8 text") from None
    return parse(text)
