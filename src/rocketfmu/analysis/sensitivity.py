"""Variance-based (Sobol) sensitivity of a study's outputs to its dispersed inputs, with SALib.

Which dispersed input drives the spread of apogee and of the landing point?  The first-order
index S1 of an input is the share of an output's variance that the input explains alone,
Var(E[Y | X_i]) / Var(Y); the total index ST adds every interaction it takes part in,
E[Var(Y | X_~i)] / Var(Y).  S1 <= ST; sum(S1) <= 1 (equal for an additive model); ST - S1
large means the input acts through interactions.

Sampling is Saltelli's scheme on a scrambled Sobol sequence (SALib.sample.sobol), without
second-order indices (``CALC_SECOND_ORDER``): N (D + 2) model runs for D inputs and base sample
N (second order would cost N (2D + 2)).  The indices and their bootstrap confidence intervals
come from SALib.analyze.sobol.

The model is any callable taking the list of case dicts (input name -> value) and returning one
row dict per case (output name -> value, and "error": None or text): :func:`run_sensitivity`
passes the flights of :func:`~rocketfmu.analysis.studies.run_study`, the tests pass analytic
functions through the same :func:`analyze`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.errors import ConfigError, RocketfmuError
from ..files import atomic_path
from .studies import Distribution, StudySpec, run_study, sigma_ellipse, table_format

#: The outputs analysed by default: apogee (m AGL), the landing point's distance from the pad
#: (m, sqrt(east^2 + north^2)) and its east and north offsets (m).
SOBOL_OUTPUTS = ("apogee_m", "landing_radius_m", "landing_east_m", "landing_north_m")
#: Second-order indices double the cost (N (2D + 2) runs); a team choosing what to measure
#: better reads S1 and ST.
CALC_SECOND_ORDER = False
#: The confidence level of the bootstrap intervals S1_conf and ST_conf (half-widths).
CONF_LEVEL = 0.95
#: Bootstrap resamples of the intervals (SALib's default is 100; 1000 steadies the interval
#: itself, at a cost negligible beside one flight).
NUM_RESAMPLES = 1000
#: Columns of the index table, one row per (output, input).
INDEX_COLUMNS = ("output", "input", "S1", "S1_conf", "ST", "ST_conf")


class FailedRuns(RocketfmuError):
    """Some model runs (flights) failed: Sobol's estimators need every run of the sample."""

    def __init__(self, failed: list[dict], total: int):
        self.failed, self.total = failed, total
        first = failed[0]
        super().__init__(f"{len(failed)} of {total} flights failed (first: case {first.get('case', '?')}: "
                         f"{first.get('error')}); Sobol indices need every flight of the Saltelli sample: "
                         "narrow the dispersions or fix the failing case")


def flights_for(n: int, d: int, calc_second_order: bool = CALC_SECOND_ORDER) -> int:
    """Model runs of Saltelli's scheme: N (D + 2), or N (2D + 2) with second-order indices."""
    return n * (2 * d + 2 if calc_second_order else d + 2)


def salib_problem(dists: dict[str, Distribution]) -> dict:
    """SALib's problem dict: a normal input as dists 'norm' with bounds [mean, sd], a uniform one
    as 'unif' with [low, high]."""
    if not dists:
        raise ConfigError("--disperse: give at least one dispersed input NAME=normal:MEAN,SIGMA or "
                          "NAME=uniform:LOW,HIGH")
    for name, d in dists.items():
        if (d.kind == "normal" and not d.b > 0) or (d.kind == "uniform" and not d.b > d.a):
            spread = f"normal:{d.a:g},{d.b:g}" if d.kind == "normal" else f"uniform:{d.a:g},{d.b:g}"
            raise ConfigError(f"--disperse {name}={spread}: a constant input has no variance to apportion; "
                              "give SIGMA > 0 or LOW < HIGH (or leave it out)")
    return {"num_vars": len(dists), "names": list(dists),
            "bounds": [[d.a, d.b] for d in dists.values()],
            "dists": ["norm" if d.kind == "normal" else "unif" for d in dists.values()]}


def saltelli_sample(dists: dict[str, Distribution], n: int, seed: int | None = None) -> tuple[dict, np.ndarray]:
    """(problem, X): the N (D + 2) x D Saltelli sample of the inputs (rows in SALib's order:
    per base point, the row of matrix A, the D rows of A with one column from B, the row of B)."""
    from SALib.sample import sobol as sobol_sample

    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ConfigError(f"-n {n!r}: the base sample N must be an integer >= 2 (N (D + 2) flights)")
    problem = salib_problem(dists)
    if n & (n - 1):
        from ..core.errors import warn
        warn(f"-n {n}: the Sobol sequence keeps its balance only for a power of 2 (e.g. {1 << n.bit_length()}); "
             "the indices converge more slowly")
    with warnings.catch_warnings():  # scipy's own power-of-2 warning: said above, in one line
        warnings.simplefilter("ignore", UserWarning)
        x = sobol_sample.sample(problem, n, calc_second_order=CALC_SECOND_ORDER, seed=seed)
    return problem, x


def base_rows(n: int, d: int) -> np.ndarray:
    """Indices of the rows of matrices A and B in a Saltelli sample (2N independent draws of the
    input distribution: the landing zone of the sample)."""
    block = d + 2 if not CALC_SECOND_ORDER else 2 * d + 2
    starts = np.arange(n) * block
    return np.sort(np.concatenate([starts, starts + block - 1]))


def output_values(rows: list[dict], name: str) -> np.ndarray:
    """One output of every row; landing_radius_m (m) is sqrt(landing_east_m^2 + landing_north_m^2)."""
    if name == "landing_radius_m" and rows and "landing_radius_m" not in rows[0]:
        return np.array([math.hypot(r["landing_east_m"], r["landing_north_m"]) for r in rows], dtype=float)
    return np.array([r[name] for r in rows], dtype=float)


def sobol_indices(problem: dict, y: np.ndarray, seed: int | None = None) -> dict:
    """SALib's Sobol analysis of one output: S1, S1_conf, ST, ST_conf (arrays, one per input).
    A constant output (zero variance) has no variance to apportion: NaN indices."""
    from SALib.analyze import sobol as sobol_analyze

    y = np.asarray(y, dtype=float)
    d = problem["num_vars"]
    if not np.var(y) > 0:
        nan = np.full(d, math.nan)
        return {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
    si = sobol_analyze.analyze(problem, y, calc_second_order=CALC_SECOND_ORDER, num_resamples=NUM_RESAMPLES,
                               conf_level=CONF_LEVEL, print_to_console=False, seed=seed)
    return {k: np.asarray(si[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


@dataclass
class Sensitivity:
    """A finished analysis: the problem, base sample N, the sample X (one row per run), the
    model's rows, the index table (dicts of INDEX_COLUMNS) and each output's mean and std."""

    problem: dict
    n: int
    x: np.ndarray
    rows: list[dict]
    indices: list[dict]
    moments: dict

    @property
    def inputs(self) -> list[str]:
        return list(self.problem["names"])

    @property
    def outputs(self) -> list[str]:
        return list(dict.fromkeys(r["output"] for r in self.indices))

    def index(self, output: str, input_: str) -> dict:
        return next(r for r in self.indices if r["output"] == output and r["input"] == input_)

    def base_rows(self) -> list[dict]:
        """The rows of matrices A and B: 2N plain draws of the inputs (for the landing zone)."""
        return [self.rows[i] for i in base_rows(self.n, self.problem["num_vars"])]


def analyze(model: Callable[[list[dict]], list[dict]], dists: dict[str, Distribution], n: int,
            seed: int | None = None, outputs: tuple[str, ...] = SOBOL_OUTPUTS) -> Sensitivity:
    """Sample the inputs (Saltelli), run the model on every case, analyse each output (Sobol).

    model(cases) -> rows, one per case in order; a row with an "error" that is not None, or a
    non-finite output, is a failed run: :class:`FailedRuns` (the estimators need every run)."""
    problem, x = saltelli_sample(dists, n, seed)
    names = problem["names"]
    cases = [{k: float(v) for k, v in zip(names, row)} for row in x]
    rows = model(cases)
    if len(rows) != len(cases):
        raise RuntimeError(f"the model returned {len(rows)} rows for {len(cases)} cases")
    failed = [{"case": i, **r} for i, r in enumerate(rows) if r.get("error") is not None]
    if failed:
        raise FailedRuns(failed, len(rows))
    indices, moments = [], {}
    for out in outputs:
        y = output_values(rows, out)
        bad = np.flatnonzero(~np.isfinite(y))
        if len(bad):
            raise FailedRuns([{"case": int(i), "error": f"{out} is {y[i]}"} for i in bad], len(rows))
        si = sobol_indices(problem, y, seed)
        moments[out] = {"mean": float(y.mean()), "std": float(y.std(ddof=1))}
        for j, name in enumerate(names):
            indices.append({"output": out, "input": name, **{k: float(si[k][j]) for k in INDEX_COLUMNS[2:]}})
    return Sensitivity(problem, n, x, rows, indices, moments)


def run_sensitivity(spec: StudySpec, dists: dict[str, Distribution], n: int, seed: int | None = None,
                    workers: int | None = None, engine: str = "local", address: str | None = None,
                    flights_out: str | Path | None = None, progress: bool = True,
                    outputs: tuple[str, ...] = SOBOL_OUTPUTS) -> Sensitivity:
    """Sobol sensitivity of the study's flights: the Saltelli sample flown by run_study (all
    cores, or Ray), its table written to flights_out when given (one row per flight)."""
    def fly(cases):
        return run_study(spec, cases, flights_out, workers, engine, address, progress)

    return analyze(fly, dists, n, seed, outputs)


def write_indices(indices: list[dict], path: str | Path) -> Path:
    """The index table (INDEX_COLUMNS), Parquet or CSV by the extension, written atomically."""
    path = Path(path)
    fmt = table_format(path)
    with atomic_path(path) as tmp:
        if fmt == "csv":
            import csv

            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                w = csv.DictWriter(fh, fieldnames=INDEX_COLUMNS)
                w.writeheader()
                w.writerows({k: r[k] for k in INDEX_COLUMNS} for r in indices)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            cols = {k: [r[k] for r in indices] for k in INDEX_COLUMNS}
            schema = pa.schema([pa.field(k, pa.string() if k in ("output", "input") else pa.float64())
                                for k in INDEX_COLUMNS])
            pq.write_table(pa.table(cols, schema=schema), tmp)
    return path


def read_indices(path: str | Path) -> list[dict]:
    """The rows of an index table written by :func:`write_indices`."""
    if table_format(path) == "csv":
        import csv

        with open(path, newline="", encoding="utf-8") as fh:
            return [{k: (v if k in ("output", "input") else float(v)) for k, v in r.items()}
                    for r in csv.DictReader(fh)]
    import pyarrow.parquet as pq
    return pq.read_table(path).to_pylist()


# ------------------------------------------------------------------ the landing zone

def landing_ellipses(rows: list[dict], ks=(1.0, 2.0, 3.0)) -> list[dict]:
    """The k-sigma ellipses of the finished rows' landing points (east/north covariance), for a
    summary: centre (m east, m north of the pad), semi-axes (m), the major axis's bearing (deg
    clockwise from north, 0-180) and the share of a 2-D normal sample inside, 1 - exp(-k^2/2)
    (39 %, 86 %, 99 %: a 2-D k-sigma ellipse holds less than the 1-D k-sigma interval)."""
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in rows if r.get("error") is None],
                   dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        return []
    out = []
    for k in ks:
        c, (a, b), ang = sigma_ellipse(pts, k)
        out.append({"k": float(k), "center_east_m": float(c[0]), "center_north_m": float(c[1]),
                    "semi_major_m": float(a), "semi_minor_m": float(b),
                    "major_bearing_deg": float((90.0 - math.degrees(ang)) % 180.0),
                    "normal_share": float(1.0 - math.exp(-k * k / 2.0))})
    return out
