"""The public API: Model, Design, simulate, campaign (optionally on Dask), compare."""
import io
import os
import tempfile
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np
import pandas as pd

from . import _native
from ._convert import from_statespace, matrix, signal_tables, vector, vertex_tables


# ---------------------------------------------------------------- models

class Model:
    """A validated plant model (docs/model-format.md).

    Build it with :func:`load_model`, :meth:`from_vertices`, :meth:`from_statespace` or
    :meth:`from_ab`. Every constructor goes through the model-file parser, so a bad model
    raises :class:`netmpc.ModelError` with the file (``"<python>"``), the field
    (``vertex[1].phi``, ``network.mati``) and the reason, as ``netmpc design`` does.
    """

    def __init__(self, native):
        self._native = native

    @classmethod
    def from_table(cls, table, origin="<python>"):
        """From a dict with the keys of the model file (``vertex`` a list of dicts)."""
        return cls(_native.model_from_table(table, origin))

    @classmethod
    def from_vertices(cls, phi=None, g=None, *, a=None, b=None, u_max=None, u_radius=None,
                      x_max, sampling_time, network, name=None, discretization=None,
                      design=None, states=None, inputs=None):
        """A polytopic model from its vertices.

        Discrete form: ``phi`` and ``g``, lists of the ``Phi_j`` (n by n) and ``G_j``
        (n by m) (or 3-D arrays; one matrix is shared by every vertex). Continuous form:
        ``a`` and ``b`` instead, discretised at ``sampling_time`` by ``discretization``
        (``"zoh"``, default, or ``"euler"``), as in the model file. The input set is a box
        ``u_max`` or a ball ``u_radius``; ``network=dict(mati=, tau_c_max=, tau_max=)``
        in samples; ``design`` the ``[design]`` table as a dict; ``states``/``inputs``
        names, ``(name, unit)`` pairs or dicts (``[[state]]``, ``[[input]]``).
        """
        continuous = a is not None or b is not None
        if continuous and (phi is not None or g is not None):
            first, second = ("phi", "g"), ("a", "b")
            raise ValueError(f"give either the discrete form {first} or the continuous "
                             f"form {second}, not both")
        x, y = (a, b) if continuous else (phi, g)
        if x is None or y is None:
            need = "a and b" if continuous else "phi and g"
            raise ValueError(f"from_vertices needs {need} (one matrix per vertex)")
        xs, ys = _per_vertex(x), _per_vertex(y)
        if len(xs) == 1 and len(ys) > 1:
            xs = xs * len(ys)
        if len(ys) == 1 and len(xs) > 1:
            ys = ys * len(xs)
        if len(xs) != len(ys):
            raise ValueError(f"{len(xs)} state matrices but {len(ys)} input matrices")
        table = {
            "name": name,
            "sampling_time": float(sampling_time),
            "discretization": discretization,
            "u_max": vector(u_max),
            "u_radius": None if u_radius is None else float(u_radius),
            "x_max": vector(x_max),
            "vertex": vertex_tables(list(zip(xs, ys)), continuous),
            "network": dict(network),
            "design": design,
            "state": signal_tables(states, "state"),
            "input": signal_tables(inputs, "input"),
        }
        return cls.from_table(table)

    @classmethod
    def from_ab(cls, pairs, *, continuous=False, **kw):
        """From a list of ``(A, B)`` pairs: discrete ``(Phi_j, G_j)``, or continuous
        ``(A_j, B_j)`` with ``continuous=True``. Other keywords as :meth:`from_vertices`."""
        xs = [p[0] for p in pairs]
        ys = [p[1] for p in pairs]
        if continuous:
            return cls.from_vertices(a=xs, b=ys, **kw)
        return cls.from_vertices(phi=xs, g=ys, **kw)

    @classmethod
    def from_statespace(cls, systems, **kw):
        """From python-control ``StateSpace`` vertices (all discrete with one ``dt``, or
        all continuous). A discrete system's ``dt`` is the sampling time; continuous ones
        need ``sampling_time=`` and are discretised (``discretization=``)."""
        if not isinstance(systems, (list, tuple)):
            systems = [systems]
        abd = [from_statespace(s) for s in systems]
        dts = {d for _, _, d in abd}
        if len(dts) != 1:
            raise ValueError("the StateSpace vertices mix sampling times (or continuous and "
                             f"discrete systems): dt = {sorted(map(str, dts))}")
        dt = dts.pop()
        pairs = [(a, b) for a, b, _ in abd]
        if dt is None:
            return cls.from_ab(pairs, continuous=True, **kw)
        if "sampling_time" in kw and abs(kw["sampling_time"] - dt) > 1e-12 * dt:
            raise ValueError(f"sampling_time = {kw['sampling_time']} but the systems have "
                             f"dt = {dt}")
        kw["sampling_time"] = dt
        return cls.from_ab(pairs, **kw)

    name = property(lambda self: self._native.name)
    n = property(lambda self: self._native.n, doc="state dimension")
    m = property(lambda self: self._native.m, doc="input dimension")
    sampling_time = property(lambda self: self._native.sampling_time)
    x_max = property(lambda self: np.array(self._native.x_max))
    input_set = property(lambda self: self._native.input_set)
    network = property(lambda self: self._native.network)

    @property
    def vertices(self):
        """The discrete vertices ``[(Phi_j, G_j), ...]`` (numpy arrays)."""
        return self._native.vertices()

    @property
    def signals(self):
        """``{"states": [{"name", "unit"}], "inputs": [...]}``."""
        return self._native.signals()

    state_names = property(lambda self: [s["name"] for s in self.signals["states"]])
    input_names = property(lambda self: [s["name"] for s in self.signals["inputs"]])

    def __repr__(self):
        return (f"<netmpc.Model {self.name!r}: n={self.n}, m={self.m}, "
                f"{len(self.vertices)} vertices, T_c={self.sampling_time}>")


def _per_vertex(x):
    arr = np.asarray(x, dtype=float) if not isinstance(x, (list, tuple)) else None
    if arr is not None:
        if arr.ndim == 3:
            return list(arr)
        return [arr]
    return list(x)


def load_model(path):
    """Read and validate a model file (docs/model-format.md)."""
    return Model(_native.load_model(os.fspath(path)))


# ---------------------------------------------------------------- designs

class Design:
    """A design artifact (docs/design-format.md): sets, gains, certificates.

    ``sets(family)`` and ``gains(family)`` give the shape matrices ``P_i``
    (``E(P) = {x : x'Px <= 1}``, index 0 the terminal set) and the gains ``K_i`` as numpy
    arrays, for ``family`` ``"dd"`` or ``"iod"``.
    """

    def __init__(self, native, summary=None):
        self._native = native
        self.summary = summary

    name = property(lambda self: self._native.name)
    n = property(lambda self: self._native.n)
    m = property(lambda self: self._native.m)
    sampling_time = property(lambda self: self._native.sampling_time)
    tau_max = property(lambda self: self._native.tau_max)
    mati = property(lambda self: self._native.mati)
    tau_c_max = property(lambda self: self._native.tau_c_max)
    t_sup = property(lambda self: self._native.t_sup)
    content_hash = property(lambda self: self._native.content_hash)
    load_record = property(lambda self: self._native.load_record)
    x_max = property(lambda self: np.array(self._native.x_max))

    def sets(self, family="dd"):
        return self._native.sets(family)

    def gains(self, family="dd"):
        return self._native.gains(family)

    def family(self, family="dd"):
        """Scalars of a family (delay bound, certified margins, terminal construction)."""
        return self._native.family_info(family)

    @property
    def vertices(self):
        return self._native.vertices()

    @property
    def claims(self):
        """The stored claims as a DataFrame (name, status, margin, detail)."""
        return pd.DataFrame(self._native.claims())

    @property
    def signals(self):
        return self._native.signals()

    state_names = property(lambda self: [s["name"] for s in self.signals["states"]])
    input_names = property(lambda self: [s["name"] for s in self.signals["inputs"]])

    @property
    def units(self):
        """``{name: unit}`` of every state and input."""
        s = self.signals
        return {x["name"]: x.get("unit", "") for x in s["states"] + s["inputs"]}

    def verify(self, samples=None, seed=None):
        """Re-check every claim without an optimizer (``netmpc verify``); a dict with
        ``verified``, the counts and the report."""
        return self._native.verify(samples, seed)

    def save(self, path):
        """Write ``DESIGN.json`` (with its content hash), readable by every CLI command."""
        self._native.save(os.fspath(path))

    def to_json(self):
        return self._native.to_json()

    def __reduce__(self):
        return (_design_from_json, (self._native.to_json(), self.summary))

    def __repr__(self):
        return (f"<netmpc.Design {self.name!r}: n={self.n}, m={self.m}, tau_max={self.tau_max},"
                f" {len(self.sets('dd'))}+{len(self.sets('iod'))} sets>")


def _design_from_json(text, summary=None):
    return Design(_native.design_from_json(text), summary)


def load_design(path, unverified=False):
    """Read a design with the load checks of every CLI command (content hash, fast
    certificates). Refused (:class:`netmpc.DesignFileError`) unless ``unverified``."""
    return Design(_native.load_design(os.fspath(path), unverified))


def design(model, *, threads=None, force=False, progress=None):
    """The offline design (``netmpc design``), with the GIL released.

    ``progress``, if given, is called with a dict per event: ``{"kind": "stage",
    "name"}``, ``{"kind": "step", "family", "index", "of"}``, ``{"kind": "note", "text"}``.
    Raises :class:`netmpc.DesignError` when a step is infeasible.
    """
    if isinstance(model, (str, os.PathLike)):
        model = load_model(model)
    native, summary = _native.design(model._native, threads, force, progress)
    return Design(native, summary)


# ---------------------------------------------------------------- runs

def _scenario(s):
    if isinstance(s, dict):
        return s
    return os.fspath(s)


def _rename(df, d):
    names = {}
    for i, s in enumerate(d.signals["states"]):
        names[f"x{i}"] = s["name"]
    for i, s in enumerate(d.signals["inputs"]):
        names[f"u{i}"] = s["name"]
    df = df.rename(columns=names)
    df.attrs["units"] = d.units
    return df


@dataclass
class SimResult:
    """One run: ``summary`` (the ``summary.json`` dict), ``trace`` (``trace.csv`` as a
    DataFrame, states and inputs under their names), ``path`` (the robot's absolute path,
    else ``None``), ``initial_state``."""
    summary: Dict[str, Any]
    trace: Optional[pd.DataFrame]
    path: Optional[pd.DataFrame] = None
    initial_state: Any = None


def simulate(design, scenario, seed=None, *, precision=None, wire="f32", compensation=None,
             trace_every=1, out=None):
    """One closed-loop networked simulation (``netmpc simulate``).

    ``scenario`` is a scenario file path or a dict in the scenario format
    (docs/scenario-format.md); ``seed`` overrides its seed. ``trace_every=0`` keeps no
    trace. ``out``, if given, is a directory that keeps ``trace.csv`` (and the robot's
    ``robot_path.csv``), else they are read from a temporary directory.
    """
    def run(dirname):
        r = _native.simulate(design._native, _scenario(scenario), dirname, seed, precision,
                             wire, compensation, trace_every)
        tp = os.path.join(dirname, "trace.csv")
        trace = _rename(pd.read_csv(tp), design) if os.path.exists(tp) else None
        pp = os.path.join(dirname, "robot_path.csv")
        path = pd.read_csv(pp) if os.path.exists(pp) else None
        return SimResult(r["summary"], trace, path, np.array(r["initial_state"]))

    if out is not None:
        os.makedirs(out, exist_ok=True)
        return run(os.fspath(out))
    with tempfile.TemporaryDirectory(prefix="netmpc-") as d:
        return run(d)


@dataclass
class CampaignResult:
    """A campaign: ``runs`` (``runs.csv`` as a DataFrame, one row per run in run order),
    ``aggregate`` (the totals and worst cases of ``campaign.json``), ``runs_csv`` (the
    exact text ``netmpc campaign`` writes) and ``manifest``."""
    runs: pd.DataFrame
    aggregate: Dict[str, Any]
    runs_csv: str
    manifest: Dict[str, Any] = field(default_factory=dict)


def _shard_task(design, scenario, seed, runs, index, count, opts, threads):
    """Runs of one shard (executed on a Dask worker)."""
    idx = [r for r, _ in _native.shard_seeds(runs, index, count, seed)]
    text = _native.campaign_runs(design._native, scenario, seed, idx, opts[0], opts[1],
                                 opts[2], threads, None)
    return index, count, text


def campaign(design, scenario, runs=100, seed=1, *, client=None, shards=None,
             precision=None, wire="f32", compensation=None, threads=None, progress=None):
    """``runs`` seeded NCS-MPC runs (``netmpc campaign``): run ``r`` has the seed
    ``run_seed(seed, r)``, as in the CLI, so the result is the CLI's for the same seeds.

    Locally the runs go in parallel on ``threads`` threads (default one per core), with
    ``progress(done, total)`` after each run. With a Dask ``client`` the campaign is split
    into ``shards`` (default: one per worker) exactly as ``--shard i/n`` splits it
    (``r % n == i``), run on the workers, and merged with the checks of ``--merge``
    (every shard once, each with exactly its runs); ``progress(done, total)`` then
    follows the shards. A scenario path must be readable on the workers.
    """
    if runs < 1:
        raise ValueError("runs must be at least 1")
    sc = _scenario(scenario)
    prec, wire_l, comp, sc_hash = _native.option_labels(sc, precision, wire, compensation)
    manifest = dict(netmpc_version=_native.__version__, runs=runs, base_seed=seed,
                    design_hash=design.content_hash, scenario_hash=sc_hash, precision=prec,
                    wire=wire_l, compensation=comp)
    opts = (precision, wire, compensation)
    if client is None:
        text = _native.campaign_runs(design._native, sc, seed, list(range(runs)), precision,
                                     wire, compensation, threads, progress)
        agg = _native.aggregate_runs(text)
        manifest.update(shard_index=0, shard_count=1)
    else:
        n = shards or max(1, len(client.scheduler_info().get("workers", {})))
        n = min(n, runs)
        futures = [client.submit(_shard_task, design, sc, seed, runs, i, n, opts, threads,
                                 pure=False) for i in range(n)]
        results = []
        from distributed import as_completed
        for f in as_completed(futures):
            results.append(f.result())
            if progress is not None:
                progress(sum(len(r[2].splitlines()) - 1 for r in results), runs)
        text, agg = _native.merge_runs(results, runs, seed, design.content_hash, sc_hash,
                                       (prec, wire_l, comp))
        manifest.update(shard_index=0, shard_count=1, merged_from=n)
    df = pd.read_csv(io.StringIO(text))
    df["failed"] = df["failed"].astype(bool)
    return CampaignResult(df, agg, text, manifest)


@dataclass
class CompareResult:
    """``netmpc compare``: ``comparison`` (``comparison.json`` of the first seed),
    ``runs`` (one row per run and scheme), ``traces`` (the first seed's per-sample trace of
    each scheme as DataFrames with named states and inputs)."""
    comparison: Dict[str, Any]
    runs: pd.DataFrame
    traces: Dict[str, pd.DataFrame]


def compare(design, scenario, runs=1, seed=None, *, ndc_solver="active-set", ndc_horizon=33,
            delta_ca=0, precision=None, wire="f32"):
    """NCS-MPC as printed, predictive NCS-MPC and MPC-NDC on identical channel tapes."""
    r = _native.compare(design._native, _scenario(scenario), runs, seed, ndc_solver,
                        ndc_horizon, delta_ca, precision, wire)
    rows = []
    for row in r["rows"]:
        flat = {}
        for k, v in row.items():
            if isinstance(v, dict):
                for kk, vv in v.items():
                    flat[f"{k}_{kk}"] = vv
            else:
                flat[k] = v
        rows.append(flat)
    df = pd.DataFrame(rows)
    lead = ["run", "seed", "scheme"]
    df = df[lead + [c for c in df.columns if c not in lead]]
    sig = design.signals
    traces = {}
    for name, t in r["traces"].items():
        d = pd.DataFrame({"t": t["t"], "tau_sc": t["tau_sc"], "tau_ca": t["tau_ca"],
                          "sent": t["sent"]})
        x = np.array(t["x"], dtype=float).reshape(len(t["t"]), -1)
        u = np.array(t["u"], dtype=float).reshape(len(t["t"]), -1)
        for i, s in enumerate(sig["states"][: x.shape[1]]):
            d[s["name"]] = x[:, i]
        for i, s in enumerate(sig["inputs"][: u.shape[1]]):
            d[s["name"]] = u[:, i]
        d.attrs["units"] = design.units
        traces[name] = d
    return CompareResult(r["comparison"], df, traces)
