"""The ``continuum-ctrl`` command line.

Subcommands are rows of :data:`COMMANDS`: each has a function that adds its arguments to
an :class:`argparse.ArgumentParser` and a function that runs it and returns the exit
status. Later subcommands (``certify``, ``bode``, ``sweep``) are new rows.

The CLI is the only part of the package that prints. Exit status: 0 on success, 2 on bad
input (an unreadable or malformed scenario, a bad option value, an output directory that
cannot be written), reported as one line ``continuum-ctrl: error: <message>`` on stderr;
``--debug`` shows the traceback instead. Warnings (e.g. :class:`FormationWarning` when the
anchor and the formation disagree) are printed as one ``continuum-ctrl: warning: ...`` line.

Exit status 3 (``certify``): the report was written but stability is not certified.
``sweep`` exits 0 once its files are written, also when single grid points failed (each
failure is in the ``error`` column, and one warning line says how many).

Examples
--------
.. code-block:: console

    $ continuum-ctrl certify examples/paper.toml --json out/paper/certificate.json
    $ continuum-ctrl simulate examples/paper.toml --out out/paper
    $ continuum-ctrl simulate examples/paper.toml --out out/big --agents 2000 --method radau
    $ continuum-ctrl sweep examples/paper.toml --out out/sweep --k1=-2:10:25 --k2=-2:10:25
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TextIO

from . import __version__
from .errors import ContinuumCtrlError, ParameterError

__all__ = ["COMMANDS", "PROG", "Command", "build_parser", "main"]

PROG = "continuum-ctrl"
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, one-line help, usage examples, arguments and runner.

    Parameters
    ----------
    name : str
        The word typed after ``continuum-ctrl``.
    help : str
        One line for ``continuum-ctrl --help``.
    examples : tuple of str
        Command lines shown in the epilogs of both help screens.
    configure : callable
        ``configure(parser)`` adds the subcommand's arguments.
    run : callable
        ``run(args) -> int`` does the work and returns the exit status.
    """

    name: str
    help: str
    examples: tuple[str, ...]
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# -- simulate --------------------------------------------------------------------------
def _configure_simulate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=_path, help="scenario file (TOML)")
    parser.add_argument(
        "--out",
        type=_path,
        required=True,
        metavar="DIR",
        help="directory for the figures and summary.json (created if missing)",
    )
    parser.add_argument(
        "--agents", type=int, metavar="N", help="override network.n_agents of the scenario"
    )
    parser.add_argument(
        "--method",
        choices=("auto", "exact", "radau"),
        help="override simulation.method of the scenario",
    )
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")


def _run_simulate(args: argparse.Namespace) -> int:
    from .plotting import paper_figures
    from .scenario import Scenario

    scenario = Scenario.from_toml(args.scenario)
    for option, name, value in (
        ("--agents", "n_agents", args.agents),
        ("--method", "method", args.method),
    ):
        if value is not None:
            try:
                scenario = scenario.with_changes(**{name: value})
            except ParameterError as exc:
                raise ParameterError(f"{option}: {exc}") from exc
    scenario.check_simulation_size()  # refuse before anything is written
    out = _output_dir(args.out)
    result = scenario.simulate()
    files = paper_figures(result, out)
    summary_path = out / "summary.json"
    summary = {
        "continuum_ctrl_version": __version__,
        "scenario_file": str(args.scenario),
        "scenario": scenario.to_dict(),
        "result": result.to_dict(),
        "files": [p.name for p in files],
    }
    summary_path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    files.append(summary_path)
    if not args.quiet:
        e0, e1 = result.formation_error[0], result.formation_error[-1]
        ratio = f" (x{e1 / e0:.3g})" if e0 > 0 else ""
        print(
            f"{scenario.name}: N = {result.n_agents} agents, method {result.stats.method}, "
            f"t in [{result.time[0]:g}, {result.time[-1]:g}]"
        )
        print(
            f"  formation error |y|: {e0:.4g} at t = {result.time[0]:g} -> "
            f"{e1:.4g} at t = {result.time[-1]:g}{ratio}"
        )
        print(f"  wrote {len(files)} files to {out}: {', '.join(p.name for p in files)}")
    return EXIT_OK


def _output_dir(path: Path, option: str = "--out", shown: Path | None = None) -> Path:
    """Create ``path`` (with parents) and check, by writing a probe file, that files can be
    created in it (``os.access`` says yes for root even where the file system refuses)."""
    label = f"{option} {path if shown is None else shown}"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError as exc:
        raise ParameterError(f"{label}: {path} exists and is not a directory") from exc
    except OSError as exc:
        raise ParameterError(
            f"{label}: cannot create directory {path} ({exc.strerror or exc})"
        ) from exc
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".continuum-ctrl-probe-")
    except OSError as exc:
        raise ParameterError(
            f"{label}: cannot write files in {path} ({exc.strerror or exc})"
        ) from exc
    os.close(fd)
    os.unlink(probe)
    return path


def _path(text: str) -> Path:
    """argparse type for paths: an empty one would silently mean the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return Path(text)


# -- certify --------------------------------------------------------------------------
EXIT_NOT_CERTIFIED = 3


def _configure_certify(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=_path, help="scenario file (TOML)")
    parser.add_argument(
        "--json",
        type=_path,
        metavar="FILE",
        help="write the certificate JSON here (parent directories are created)",
    )
    parser.add_argument(
        "--out",
        type=_path,
        metavar="DIR",
        help="write report.html, report.md (with PNG figures) and certificate.json here",
    )
    parser.add_argument(
        "--convergence",
        type=_int_list,
        metavar="N1,N2,...",
        help="chain sizes of the convergence study in N (default with --out: "
        "10,20,40,80,160); without --out it is added to the JSON and printed",
    )
    parser.add_argument(
        "--agents", type=int, metavar="N", help="override network.n_agents of the scenario"
    )
    parser.add_argument(
        "--structure",
        choices=("auto", "dense", "block-diagonal", "natural"),
        default="auto",
        help="Lyapunov matrix P: dense or block-diagonal (LMIs solved by cvxpy, N <= 500), or "
        "natural (P = c*inv(D) (x) W, O(N), no solver); auto: dense up to N = 12, "
        "block-diagonal up to 200, natural beyond",
    )
    parser.add_argument(
        "--no-simulate",
        action="store_true",
        help="skip the simulation that checks Theorems 1-2 along a trajectory",
    )
    parser.add_argument("--quiet", action="store_true", help="print nothing")


def _run_certify(args: argparse.Namespace) -> int:
    if args.json is None and args.out is None:
        raise ParameterError("certify needs --json FILE and/or --out DIR")
    scenario = _load(args)
    target = None if args.json is None else _output_file(args.json, "--json")
    out = None if args.out is None else _output_dir(args.out)
    progress = _progress(args.quiet)
    progress("certifying", 0, 1)
    cert = scenario.certify(structure=args.structure, simulate=not args.no_simulate)
    payload = cert.to_dict()
    payload["continuum_ctrl_version"] = __version__
    payload["scenario_file"] = str(args.scenario)
    written: list[Path] = []
    if out is not None:
        from .report import CONVERGENCE_SIZES, build_report

        sizes = CONVERGENCE_SIZES if args.convergence is None else args.convergence
        report = build_report(cert, convergence_sizes=sizes, progress=progress)
        report.data["continuum_ctrl_version"] = __version__
        report.data["scenario_file"] = str(args.scenario)
        written += report.write(out)
        payload = report.data
    elif args.convergence is not None:
        from .analysis.certificate import _json_ready
        from .report import convergence_table

        payload["convergence"] = _json_ready(
            convergence_table(scenario, args.convergence, progress)
        )
    progress("done", 1, 1)
    if target is not None:
        text = json.dumps(payload, indent=2, allow_nan=False, ensure_ascii=False)
        target.write_text(text + "\n")
        written.append(target)
    if not args.quiet:
        status = cert.stability.status
        print(f"{scenario.name}: N = {scenario.n_agents} agents, stability {status}")
        print(f"  {cert.verdict}")
        if out is None and args.convergence is not None:
            print(_convergence_text(payload["convergence"]))
        print(f"  wrote {', '.join(str(p) for p in written)}")
    return EXIT_OK if cert.certified_stable else EXIT_NOT_CERTIFIED


def _convergence_text(rows: list[dict[str, Any]]) -> str:
    """The convergence table in N as aligned text (decay rate and H∞ per channel)."""
    from .report import fmt

    if rows and "hinf" in rows[0]:
        channels = list(rows[0]["hinf"])
        values = [[r["hinf"][c] for c in channels] for r in rows]
        orders = [[r["hinf_order"][c] for c in channels] for r in rows]
        refs = [rows[-1]["hinf_analytic"][c] for c in channels]
    else:
        channels = ["w->leader_error", "w->formation_error"]
        values = [[r["hinf_leader"], r["hinf_formation"]] for r in rows]
        orders = [[None, r.get("hinf_formation_order")] for r in rows]
        refs = [rows[-1]["hinf_leader_analytic"], rows[-1]["hinf_formation_analytic"]]
    head = ["N", "decay rate", "order"] + [x for c in channels for x in (f"H∞ {c}", "order")]
    lines = [head]
    for r, vals, ords in zip(rows, values, orders, strict=True):
        cells = [fmt(r["n_agents"]), fmt(r["decay_rate"]), fmt(r.get("decay_rate_order"))]
        lines.append(cells + [fmt(x) for v, o in zip(vals, ords, strict=True) for x in (v, o)])
    lines.append(
        ["PDE", fmt(rows[-1]["decay_rate_analytic"]), ""] + [x for v in refs for x in (fmt(v), "")]
    )
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    return "\n".join(
        "  " + "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in lines
    )


def _load(args: argparse.Namespace) -> Any:
    from .scenario import Scenario

    scenario = Scenario.from_toml(args.scenario)
    if getattr(args, "agents", None) is not None:
        try:
            scenario = scenario.with_changes(n_agents=args.agents)
        except ParameterError as exc:
            raise ParameterError(f"--agents: {exc}") from exc
    return scenario


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected integers like 10,20,40, got {text!r}") from exc
    if not values or min(values) < 2:
        raise argparse.ArgumentTypeError(f"chain sizes must be >= 2, got {text!r}")
    return values


def _gain(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--K takes 2 or 4 numbers, got {text!r}") from exc
    if len(values) not in (2, 4):
        raise argparse.ArgumentTypeError(
            f"--K takes 2 numbers (diagonal) or 4 (row-major 2x2), got {text!r}"
        )
    return values


def _progress(quiet: bool) -> Callable[[str, int, int], None]:
    """A one-line progress display on stderr when it is a terminal; silent otherwise."""
    stream = sys.stderr
    if quiet or not stream.isatty():
        return lambda message, done, total: None

    def show(message: str, done: int, total: int) -> None:
        width = 24
        filled = int(width * done / max(total, 1))
        end = "\n" if done >= total and message == "done" else ""
        stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {message:<40}{end}")
        stream.flush()

    return show


# -- bode -------------------------------------------------------------------------------
def _configure_bode(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=_path, help="scenario file (TOML)")
    parser.add_argument(
        "--out", type=_path, required=True, metavar="FILE.png", help="figure file to write (PNG)"
    )
    parser.add_argument(
        "--K",
        type=_gain,
        action="append",
        metavar="'k1 k2'",
        help="a leader gain to compare (repeatable): two numbers for diag(k1, k2) or four "
        "for a full 2x2 matrix; default the scenario's K",
    )
    parser.add_argument(
        "--agents", type=int, metavar="N", help="override network.n_agents of the scenario"
    )
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")


def _run_bode(args: argparse.Namespace) -> int:
    import numpy as np

    from .plotting import plot_bode

    scenario = _load(args)
    if args.out.suffix.lower() != ".png":
        raise ParameterError(f"--out {args.out}: the figure is written as PNG (use .png)")
    target = _output_file(args.out, "--out")
    base = scenario.network
    gains = (
        [base.gain]
        if not args.K
        else [np.diag(k) if len(k) == 2 else np.reshape(k, (2, 2)) for k in args.K]
    )
    nets = []
    for k in gains:
        try:
            nets.append(base.with_gain(k))  # keeps a general network's terms and ends
        except ParameterError as exc:
            raise ParameterError(f"--K: {exc}") from exc
    fig = plot_bode(nets, scenario.n_agents)
    fig.savefig(target, dpi=100)
    if not args.quiet:
        print(
            f"{scenario.name}: Bode / singular values of {len(nets)} leader gain(s), "
            f"N = {scenario.n_agents}; wrote {target}"
        )
    return EXIT_OK


# -- sweep ------------------------------------------------------------------------------
DEFAULT_K_AXIS = "-2:10:13"


def _axis_values(text: str) -> list[float]:
    """``START:STOP:COUNT`` (evenly spaced, both ends included) or a list ``a,b,c``."""
    import numpy as np

    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            values = np.linspace(float(start), float(stop), n).tolist()
        else:
            values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"expected START:STOP:COUNT (e.g. -2:10:13) or numbers a,b,c, got {text!r}"
        ) from exc
    if not values or not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return [float(v) for v in values]


def _configure_sweep(parser: argparse.ArgumentParser) -> None:
    from .sweep import DEFAULT_METRICS, METRICS

    parser.add_argument("scenario", type=_path, help="scenario file (TOML): D, K, N defaults")
    parser.add_argument(
        "--out",
        type=_path,
        required=True,
        metavar="DIR",
        help="directory for sweep.png, sweep.csv and sweep.json (created if missing)",
    )
    for name, axis in (("--k1", "first"), ("--k2", "second")):
        parser.add_argument(
            name,
            type=_axis_values,
            default=None,
            metavar="START:STOP:COUNT|a,b,...",
            help=f"values of the {axis} diagonal leader gain, K = diag(k1, k2) "
            f"(default {DEFAULT_K_AXIS}; 0 for a backstepping scenario, which has no K); write "
            f"{name}=-2:10:13 when the value starts with a minus sign",
        )
    parser.add_argument(
        "--D",
        type=_diffusion,
        action="append",
        metavar="'d1 d2'",
        help="a diffusion to sweep (repeatable): two numbers for diag(d1, d2) or four for "
        "a 2x2 matrix; default the scenario's D",
    )
    parser.add_argument(
        "--reaction",
        type=_two_or_four("--reaction"),
        action="append",
        metavar="'l1 l2'",
        help="a reaction term Λ to sweep (repeatable; issue 6's x_t = D x_θθ + Λ x): two "
        "numbers for diag(l1, l2) or four for a 2x2 matrix; default the scenario's Λ",
    )
    parser.add_argument(
        "--agents",
        type=_int_list,
        dest="sizes",
        metavar="N1,N2,...",
        help="chain sizes to sweep; default the scenario's network.n_agents",
    )
    parser.add_argument(
        "--metrics",
        type=lambda text: tuple(m.strip() for m in text.split(",") if m.strip()),
        default=DEFAULT_METRICS,
        metavar="M1,M2,...",
        help=f"what to record per point, from {', '.join(METRICS)} "
        f"(default {','.join(DEFAULT_METRICS)})",
    )
    parser.add_argument(
        "--executor",
        choices=("processes", "serial", "dask"),
        default="processes",
        help="processes: 2 local worker processes (default); serial: this process; dask: a "
        "Dask distributed cluster (optional extra continuum_ctrl[dask])",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --executor dask: the scheduler to connect to (e.g. tcp://host:8786); "
        "default a local cluster in this process",
    )
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")


def _two_or_four(option: str) -> Callable[[str], list[float]]:
    """argparse type: 2 numbers (a diagonal) or 4 (a row-major 2x2) for ``option``."""

    def parse(text: str) -> list[float]:
        try:
            values = [float(v) for v in text.replace(",", " ").split()]
        except ValueError as exc:
            raise argparse.ArgumentTypeError(
                f"{option} takes 2 or 4 numbers, got {text!r}"
            ) from exc
        if len(values) not in (2, 4) or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(
                f"{option} takes 2 finite numbers (diagonal) or 4 (row-major 2x2), got {text!r}"
            )
        return values

    return parse


_diffusion = _two_or_four("--D")


@contextlib.contextmanager
def _sweep_executor(name: str, scheduler: str | None) -> Iterator[Any]:
    """The executor for ``--executor``: None (local processes), "serial" or Dask's."""
    if scheduler is not None and name != "dask":
        raise ParameterError("--scheduler: only used with --executor dask")
    if name == "serial":
        yield "serial"
        return
    if name == "processes":
        yield None
        return
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise ParameterError(
            "--executor dask: dask.distributed is not installed "
            "(pip install 'continuum_ctrl[dask]')"
        ) from exc
    try:
        client = Client(scheduler) if scheduler else Client(processes=False)
    except (OSError, ValueError, TimeoutError) as exc:
        raise ParameterError(f"--scheduler {scheduler}: cannot connect ({exc})") from exc
    with client:
        yield client.get_executor()


def _run_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from .model import FormationNetwork
    from .sweep import METRICS, run_sweep_from_scenario

    scenario = _load(args)  # validates the file before any work
    bad = [m for m in args.metrics if m not in METRICS]
    if bad or not args.metrics:
        raise ParameterError(f"--metrics: unknown {bad or '(empty)'}; choose from {list(METRICS)}")
    diffusions = None
    if args.D:
        diffusions = []
        for d in args.D:
            matrix = np.diag(d) if len(d) == 2 else np.reshape(d, (2, 2))
            try:
                FormationNetwork(matrix, np.zeros((2, 2)))
            except ParameterError as exc:
                raise ParameterError(f"--D: {exc}") from exc
            diffusions.append(matrix)
    from .leaders import BacksteppingLeader

    no_k = isinstance(getattr(scenario.network, "leader_law", None), BacksteppingLeader)
    k_axes = [
        given if given is not None else ((0.0,) if no_k else _axis_values(DEFAULT_K_AXIS))
        for given in (args.k1, args.k2)
    ]
    reactions = None
    if args.reaction:
        reactions = [np.diag(v) if len(v) == 2 else np.reshape(v, (2, 2)) for v in args.reaction]
    out = _output_dir(args.out)
    progress = _progress(args.quiet)
    with _sweep_executor(args.executor, args.scheduler) as executor:
        result = run_sweep_from_scenario(
            args.scenario,
            k1=k_axes[0],
            k2=k_axes[1],
            out_dir=out,
            executor=executor,
            diffusions=diffusions,
            reactions=reactions,
            n_agents=None if args.sizes is None else list(args.sizes),
            metrics=args.metrics,
            progress=progress,
        )
    progress("done", 1, 1)
    failed = result.errors
    if failed:
        warnings.warn(
            f"{len(failed)} of {len(result.records)} grid points failed; see the 'error' "
            f"column of sweep.csv (first: {failed[0]['error']})",
            stacklevel=1,
        )
    if not args.quiet:
        shape = " x ".join(str(v) for v in result.shape)
        stable = "stable" in result.metrics and int(np.nansum(result.column("stable")))
        counted = f", {stable} of {len(result.records)} stable" if stable is not False else ""
        print(
            f"{scenario.name}: swept {shape} ((D, Λ), N, k1, k2) grid points{counted} in "
            f"{result.seconds:.3g} s ({result.executor})"
        )
        print(f"  wrote sweep.png, sweep.csv, sweep.json to {out}")
    return EXIT_OK


def _output_file(path: Path, option: str) -> Path:
    """Check that ``path`` can be written (creating its parent directories)."""
    if path.is_dir():
        raise ParameterError(f"{option} {path}: is a directory, not a file")
    _output_dir(path.parent if str(path.parent) else Path("."), option, shown=path)
    return path


COMMANDS: tuple[Command, ...] = (
    Command(
        name="simulate",
        help="simulate a scenario and write the paper's figures and summary.json",
        examples=(
            "continuum-ctrl simulate examples/paper.toml --out out/paper",
            "continuum-ctrl simulate examples/paper.toml --out out/big --agents 2000 "
            "--method radau",
        ),
        configure=_configure_simulate,
        run=_run_simulate,
    ),
    Command(
        name="certify",
        help="certify the closed loop (spectrum, H-infinity, LMIs) and check the paper's "
        "claims; exit 0 if stability is certified, 3 if not",
        examples=(
            "continuum-ctrl certify examples/paper.toml --out out/report",
            "continuum-ctrl certify examples/paper.toml --json cert.json --agents 50",
            "continuum-ctrl certify examples/paper.toml --json big.json --agents 10000",
        ),
        configure=_configure_certify,
        run=_run_certify,
    ),
    Command(
        name="bode",
        help="Bode and singular-value plots of disturbance rejection, for one or several K",
        examples=(
            "continuum-ctrl bode examples/paper.toml --out bode.png",
            "continuum-ctrl bode examples/paper.toml --out bode.png --K '5 8' --K '1 1' --K '0 0'",
        ),
        configure=_configure_bode,
        run=_run_bode,
    ),
    Command(
        name="sweep",
        help="stability and gain map over leader gains K = diag(k1, k2) (and D, N): "
        "sweep.png, sweep.csv, sweep.json",
        examples=(
            "continuum-ctrl sweep examples/paper.toml --out out/sweep",
            "continuum-ctrl sweep examples/paper.toml --out out/sweep --k1=-2:10:25 "
            "--k2 0,1,5,8 --agents 100,1000",
            "continuum-ctrl sweep examples/paper.toml --out out/sweep --metrics "
            "decay_rate,stable,hinf_leader,gamma_leader --executor dask",
        ),
        configure=_configure_sweep,
        run=_run_sweep,
    ),
)
"""The subcommands, in the order ``--help`` lists them."""


# -- parser and entry point ------------------------------------------------------------
def _epilog(commands: Sequence[Command]) -> str:
    lines = ["examples:"]
    lines += [f"  {example}" for command in commands for example in command.examples]
    return "\n".join(lines)


class _UsageError(ParameterError):
    """A command-line usage error (argparse's), reported as one line like any bad input."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises :class:`_UsageError` instead of printing the usage block."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser: global options and one subparser per row of :data:`COMMANDS`."""
    parser = _Parser(
        prog=PROG,
        description="Formation control of large sensor swarms as a boundary-controlled "
        "heat equation (Qian & Cui, Axioms 2023).",
        epilog=_epilog(COMMANDS),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the full traceback when something fails"
    )
    # ``--debug`` is also accepted after the subcommand; SUPPRESS keeps the subparser from
    # resetting a ``--debug`` given before it.
    common = _Parser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the full traceback when something fails",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        sub = subparsers.add_parser(
            command.name,
            help=command.help,
            description=command.help[:1].upper() + command.help[1:] + ".",
            epilog=_epilog([command]),
            formatter_class=argparse.RawDescriptionHelpFormatter,
            parents=[common],
        )
        command.configure(sub)
        sub.set_defaults(run=command.run)
    return parser


@contextlib.contextmanager
def _one_line_warnings(stream: TextIO) -> Iterator[None]:
    """Show each warning as one ``continuum-ctrl: warning: ...`` line on ``stream``."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        print(f"{PROG}: warning: {message}", file=stream)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _error(message: str) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (the console script exits with it).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success (also for ``--help`` and ``--version``), 2 on bad input, 130 when
        interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        return _error(str(exc))
    except SystemExit as exc:  # --help and --version
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_BAD_INPUT)
    debug = bool(getattr(args, "debug", False))
    try:
        if debug:
            return int(args.run(args))
        with _one_line_warnings(sys.stderr):
            return int(args.run(args))
    except (ContinuumCtrlError, OSError) as exc:
        if debug:
            raise
        return _error(_describe(exc))
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _describe(exc: BaseException) -> str:
    """One-line message: an OSError as 'strerror: filename', anything else as str()."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}: {exc.filename}" if exc.filename else exc.strerror
    return str(exc) or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
