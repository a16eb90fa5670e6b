"""The ``brakesim`` command: run, rerun-from, export, validate, list, compare, analyze,
sweep; ``brakesim --version``.

Thin on purpose: parse the arguments, load the scenario, call the library, print.

Exit status, for every command:

- 0: ok;
- 1: a run failed: it did not finish ``ok`` (diverged, error, incomplete), or its outputs
  could not be written (e.g. the disk filled up);
- 2: bad input: a scenario file or option (``ScenarioError``, ``ValueError``, a missing
  file), an unusable output folder (a file, not writable, full, holding other files,
  locked by another run);
- 128 + the signal when a signal stopped it: 130 (SIGINT, Ctrl-C), 143 (SIGTERM); the
  outputs of what was simulated are finished first;
- 3: an internal error (a bug): a two-line message, the traceback with
  ``BRAKESIM_DEBUG=1``.

Output piped into a program that stops reading (``brakesim list | head -1``) ends the
command quietly with status 141 (128 + SIGPIPE), as other command-line tools do.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import traceback
from pathlib import Path
from typing import Any

from brakesim.record.outdir import OutputWriteError
from brakesim.scenario import find_scenario, load_scenario, scenario_dirs

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR = 0, 1, 2, 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT; SIGTERM gives 143
DEBUG_ENV = "BRAKESIM_DEBUG"  # set to 1: an internal error prints its traceback


def _find(name: str) -> Path:
    """``find_scenario``, saying so when the repository's ``scenarios/...`` path is not in
    this folder and the shipped file is used instead."""
    path = find_scenario(name)
    if Path(name).parts[:1] == ("scenarios",) and not Path(name).exists() and path.is_file():
        print(f"{name}: not in this folder; using the shipped {path}", file=sys.stderr)
    return path


def _load(args: argparse.Namespace, names: list[str]) -> list[tuple[str, Any]]:
    """(name as given, scenario) of each scenario argument."""
    return [(name, load_scenario(_find(name), args.set or ())) for name in names]


def _output_folders(args: argparse.Namespace, loaded: list[tuple[str, Any]]) -> list[Path]:
    """Where each scenario writes: ``--out`` for one scenario, ``--out/<name>`` for
    several, ``runs/<name>`` without ``--out``. Two scenarios that would write into one
    folder (the same ``name:``) are refused with a ``ValueError`` naming both files."""
    from brakesim.runner import default_out

    folders: list[Path] = []
    seen: dict[str, str] = {}
    for name, s in loaded:
        if args.out:
            out = Path(args.out) / s.name if len(loaded) > 1 else Path(args.out)
        else:
            out = default_out(s, args.set or ())
        key = os.path.abspath(out)
        if key in seen:
            raise ValueError(f"{name}: scenario name {s.name!r} is also the name of "
                             f"{seen[key]}, so both would write to {out}; give each file its "
                             "own name: (or run them one at a time, each with its --out)")
        seen[key] = name
        folders.append(out)
    return folders


def cmd_run(args: argparse.Namespace) -> int:
    from brakesim.runner import StopSignals, check_outputs, run_scenario

    loaded = _load(args, args.scenario)
    folders = _output_folders(args, loaded)
    for (_, s), out in zip(loaded, folders, strict=True):  # every location before any run
        check_outputs(s, out)
    _say_if_compiling(args)
    worst, interrupted = EXIT_OK, False
    with StopSignals(then="ignore") as stop:  # the exit status says how it stopped
        for (_, s), out in zip(loaded, folders, strict=True):
            if stop.signum is not None:
                break
            summary = run_scenario(s, out, progress=not args.quiet, outputs=True,
                                   overrides=args.set or (), command=_command(args)).summary
            code = _report(s, summary, out)
            if code == EXIT_INTERRUPTED:
                interrupted = True
                break
            worst = max(worst, code)
    if stop.signum is not None:  # from here on both signals are ignored: it only exits
        return 128 + stop.signum
    return EXIT_INTERRUPTED if interrupted else worst


def _command(args: argparse.Namespace) -> str:
    """This command line, as recorded in a run's provenance."""
    return shlex.join(["brakesim", *args.argv])


def _report(s: Any, summary: dict, out: Path) -> int:
    """Print a run's summary and where its outputs are; its exit status."""
    from brakesim.runner import format_summary

    print(format_summary(summary))
    if summary.get("engine") == "python":
        print("  ran in the Python loop: "
              f"{summary.get('engine_reason') or 'no reason given'}")
    print(f"  outputs in {out}/")
    if summary["status"] == "interrupted":
        print(f"{s.name}: {summary['message']}"
              + (f" ({summary['stopped_by']})" if "stopped_by" in summary else "")
              + f"; the outputs of what was simulated are in {out}/", file=sys.stderr)
        return EXIT_INTERRUPTED
    if summary["status"] != "ok":
        print(f"error: {s.name}: run {summary['status']}: {summary['message']}",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK


def cmd_rerun_from(args: argparse.Namespace) -> int:
    """Run again the run kept in a folder (:func:`brakesim.runner.rerun_from`)."""
    from brakesim.runner import StopSignals, check_outputs, rerun_checks, rerun_from, rerun_out

    s, prov, _ = rerun_checks(args.folder)
    out = Path(args.out) if args.out else rerun_out(args.folder)
    check_outputs(s, out)
    _say_if_compiling(args)
    with StopSignals(then="ignore") as stop:
        run = rerun_from(args.folder, out, progress=not args.quiet, command=_command(args))
        code = _report(s, run.summary, out)
        same = run.summary["provenance"]["content_hash"] == prov.get("content_hash")
        print(f"  re-run of {args.folder} ({'same' if same else 'a different'} content hash "
              f"{run.summary['provenance']['content_hash']})")
    if stop.signum is not None:
        return 128 + stop.signum
    return code


def cmd_export(args: argparse.Namespace) -> int:
    """A run folder's series (``series.npz``) as CSV, Parquet or a MATLAB file."""
    from brakesim.export import export, load_series

    folder = Path(args.folder)
    if not folder.is_dir():
        raise ValueError(f"{folder}: no such run folder")
    out = Path(args.out) if args.out else folder.parent / f"{folder.name}.{args.format}"
    result = load_series(folder)
    export(result, out, args.format)
    print(f"{out}: {len(result.time_s)} samples of {folder.name} ({args.format})")
    return EXIT_OK


def versions_text() -> str:
    """``brakesim --version``: brakesim's version, then Python's and the dependencies'."""
    from brakesim.provenance import versions

    v = versions()
    rest = ", ".join(f"{k} {x}" for k, x in v.items() if k != "brakesim")
    return f"brakesim {v['brakesim']} ({rest})"


def _say_if_compiling(args: argparse.Namespace) -> None:
    """A note on stderr when the compiled stepping loop is not in numba's cache yet."""
    if getattr(args, "quiet", False):
        return
    from brakesim.core import loop, mujoco_c

    if mujoco_c.available() and not loop.compiled_on_disk():
        print("compiling brakesim's stepping loop (once after an install, 10-20 s) ...",
              file=sys.stderr, flush=True)


def cmd_validate(args: argparse.Namespace) -> int:
    """What ``run`` checks before its first step (:func:`brakesim.runner.check`: the
    scenario builds, its output folder can be used), for every file, without running."""
    from brakesim.runner import check

    bad = 0
    loaded = []
    for name in args.scenario:
        try:
            loaded.extend(_load(args, [name]))
        except (ValueError, FileNotFoundError) as exc:  # ScenarioError is a ValueError
            print(f"error: {exc}", file=sys.stderr)
            bad = EXIT_BAD_INPUT
    try:
        folders = _output_folders(args, loaded)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for (name, s), out in zip(loaded, folders, strict=True):
        try:
            check(s, out)
            print(f"{name}: ok ({s.model}, {s.initial_speed_mps * 3.6:.0f} km/h, "
                  f"{s.road.surface}, control {s.control.kind})")
        except (ValueError, FileNotFoundError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad = EXIT_BAD_INPUT
    return bad


def _description(path: Path) -> str:
    """The ``description:`` line of a YAML file ("(unreadable)" if it does not parse)."""
    from brakesim.yaml_io import load_file

    try:
        data = load_file(path)[0]
    except (ValueError, OSError):
        return "(unreadable)"
    return str(data.get("description", "")) if isinstance(data, dict) else ""


def _shipped(sub: str) -> list[Path]:
    """The shipped YAML files in ``scenarios/<sub>`` (first folder wins per name)."""
    seen: dict[str, Path] = {}
    for d in scenario_dirs():
        for p in sorted((d / sub).glob("*.yaml")):
            seen.setdefault(p.name, p)
    return [seen[k] for k in sorted(seen)]


def cmd_list(args: argparse.Namespace) -> int:
    from brakesim.scenario import controller_kinds
    from brakesim.tyre import SURFACES, peak_mu
    from brakesim.vehicle import MODEL_NAMES, models_dir

    for title, sub, how in (("scenarios", ".", "brakesim run NAME"),
                            ("sweeps", "sweeps", "brakesim sweep NAME"),
                            ("designs", "designs", "brakesim analyze NAME")):
        print(f"{title} ({how}):")
        for p in _shipped(sub):
            print(f"  {p.stem:<32} {_description(p)}")
    print("models:")
    for m in MODEL_NAMES:
        print(f"  {m:<32} {models_dir() / (m + '.xml')}")
    print("surfaces (Burckhardt peak mu):")
    for s in SURFACES:
        print(f"  {s:<32} {peak_mu(s):.3f}")
    print("controllers:", ", ".join(controller_kinds()))
    print("tyres: burckhardt, magic_formula (.tir:",
          ", ".join(p.name for p in sorted((models_dir() / "tyres").glob("*.tir"))) + ")")
    return 0


DEFAULT_COMPARE = "none,slip_pid,rule_based"  # compare's controllers without an option


def cmd_compare(args: argparse.Namespace) -> int:
    from brakesim.compare import compare

    listed = args.controllers if args.controllers is not None else (
        "" if args.controller else DEFAULT_COMPARE)
    kinds = [k.strip() for k in listed.split(",") if k.strip()]
    kinds += [k.strip() for k in args.controller or () if k.strip()]
    table = compare([_find(n) for n in args.scenario], kinds, out_dir=args.out,
                    overrides=args.set or ())
    print(table)
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from brakesim.analysis.design import format_table, run_analysis

    path = _find(args.design)
    out = Path(args.out) if args.out else Path("runs") / f"analysis_{path.stem}"
    result = run_analysis(path, out)
    print(format_table(result))
    print(f"  analysis.json and figures in {out}/")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from brakesim.sweep import main as sweep_main

    _say_if_compiling(args)
    path = _find(args.sweep)
    args.sweep = str(path)
    return sweep_main(args)


def cmd_certify(args: argparse.Namespace) -> int:
    """``brakesim certify r13h``: the anti-lock tests of UN Regulation No 13-H Annex 6;
    0 when every clause passes, 1 when one fails, 2 for bad input."""
    import time

    from brakesim.certify.r13h import run_r13h
    from brakesim.certify.report import clause_lines, overall, write_report
    from brakesim.compare import controller_label

    try:
        label = controller_label(args.controller)  # a controller file is checked here
    except ValueError as exc:
        raise ValueError(f"--controller: {exc}") from None
    out = Path(args.out) if args.out else Path("runs") / f"certify_r13h_{_safe_name(label)}"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is a file, not a folder")
    only = [t.strip() for t in args.only.split(",")] if args.only else None
    limits = _limit_overrides(args.limit or [])
    _say_if_compiling(args)
    t0 = time.perf_counter()
    log = (lambda _: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    vehicle = {k: v for k, v in (("steering_ratio", args.steering_ratio),
                                 ("vmax_kmh", args.vmax_kmh)) if v is not None}
    campaign = run_r13h(args.controller, high=args.high, low=args.low, only=only,
                        limits=limits, log=log, overrides=args.set or [],
                        **vehicle)  # else run_r13h's defaults
    wall = time.perf_counter() - t0
    paths = write_report(campaign, out, wall)
    for line in clause_lines(campaign):
        print(line)
    print(f"r13h {label}: {overall(campaign)} in {wall:.1f} s; report in "
          f"{paths['md']}, {paths['json']}, figure {paths['figure']}")
    return EXIT_OK if overall(campaign) == "PASS" else EXIT_RUN_FAILED


def _limit_overrides(items: list[str]) -> dict[str, float]:
    """``--limit KEY=VALUE`` arguments as ``{key: value}``; ``ValueError`` naming the
    argument for one that is not ``KEY=NUMBER`` (the keys are checked by ``run_r13h``)."""
    out: dict[str, float] = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            if not sep or not key.strip():
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--limit {item!r}: expected KEY=NUMBER, for example "
                             f"brief_lock_s=0.1") from None
    return out


def _safe_name(label: str) -> str:
    """``label`` as part of a folder name: every character but letters, digits and
    ``._=+,-`` replaced by ``_``."""
    from brakesim.runner import _safe

    return _safe(label)


class _Version(argparse.Action):
    """``--version``: :func:`versions_text` on one line, then exit 0."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(versions_text())
        parser.exit()


SET_HELP = ("override a scenario field (repeatable), the value read as YAML, e.g. --set "
            "road.surface=snow --set v0_kmh=80")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="brakesim",
        description="MuJoCo-based braking simulator for ABS and wheel-slip control design.",
    )
    p.add_argument("--version", action=_Version, nargs=0,
                   help="print brakesim's version and its main dependencies' and exit")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run scenario files and write their outputs")
    r.add_argument("scenario", nargs="+", help="scenario YAML file(s) or shipped names")
    r.add_argument("--out", help="output folder (default runs/<scenario name>/, or "
                                 "runs/<name>+<key>=<value>.../ with --set)")
    r.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help=SET_HELP)
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    rr = sub.add_parser("rerun-from", help="run again a run kept in its output folder")
    rr.add_argument("folder", help="a run's output folder (holding scenario.resolved.yaml "
                                   "and provenance.json)")
    rr.add_argument("--out", help="output folder (default <folder>-rerun/ beside it)")
    rr.add_argument("--quiet", action="store_true", help="no progress bar")
    rr.set_defaults(func=cmd_rerun_from)

    e = sub.add_parser("export", help="a run's time series as CSV, Parquet or MATLAB .mat")
    e.add_argument("folder", help="a run's output folder (holding series.npz)")
    e.add_argument("--format", choices=("csv", "parquet", "mat"), default="csv",
                   help="file format (default csv)")
    e.add_argument("--out", help="file to write (default <folder>.<format> beside the "
                                 "folder)")
    e.set_defaults(func=cmd_export)

    v = sub.add_parser("validate", help="check scenario files without running them")
    v.add_argument("scenario", nargs="+", help="scenario YAML file(s) or shipped names")
    v.add_argument("--out", help="output folder to check, as for run (default "
                                 "runs/<scenario name>/)")
    v.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help=SET_HELP)
    v.set_defaults(func=cmd_validate)

    ls = sub.add_parser("list", help="shipped scenarios, sweeps, designs, models, surfaces "
                                     "and controllers")
    ls.set_defaults(func=cmd_list)

    c = sub.add_parser("compare", help="run one manoeuvre with several controllers")
    c.add_argument("scenario", nargs="+", help="scenario YAML file(s) or shipped names, each "
                                               "run with every controller")
    c.add_argument("--controllers", default=None,
                   help="comma-separated controller kinds or controller files (YAML holding "
                        f"a control: block; default {DEFAULT_COMPARE})")
    c.add_argument("--controller", action="append", metavar="KIND|FILE",
                   help="one more controller (repeatable): a kind, or a controller file "
                        "(YAML holding a control: block, e.g. {kind: fmu, params: {path: "
                        "abs.fmu, ...}}, paths relative to it; its label is its name: or "
                        "its stem); alone, only these run")
    c.add_argument("--out", default=None, help="folder for compare.png and compare.json "
                                               "(default runs/compare_<first name>/)")
    c.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                   help=SET_HELP + "; applied to every scenario before the controller")
    c.set_defaults(func=cmd_compare)

    a = sub.add_parser("analyze", help="frequency-domain design analysis of a slip loop")
    a.add_argument("design", help="design YAML (e.g. scenarios/designs/seed_example_3_17.yaml)")
    a.add_argument("--out", help="output folder (default runs/analysis_<name>/)")
    a.set_defaults(func=cmd_analyze)

    sw = sub.add_parser("sweep", help="run a parameter sweep locally or on a Dask cluster")
    sw.add_argument("sweep", help="sweep YAML (e.g. scenarios/sweeps/robustness.yaml)")
    sw.add_argument("--out", help="output folder (default runs/sweep_<name>/)")
    sw.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    sw.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port)")
    sw.add_argument("--limit", type=int, default=None, help="run at most this many points")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--plot", metavar="x=COL,y=COL,color=COL", default=None,
                    help="what sweep.png draws, e.g. x=actuator.delay_s,"
                         "y=kpi.stopping_distance_m,color=road.surface (x and y may join "
                         "columns with +; default: every swept column against stopping "
                         "distance and adhesion utilisation, coloured by outcome)")
    sw.add_argument("--engine", choices=("compiled", "per_point"), default="compiled",
                    help="how local workers run the points (default compiled: cached "
                         "scenarios and vehicles, the compiled loop; per_point: each point "
                         "built from the files; the rows are the same)")
    sw.set_defaults(func=cmd_sweep)

    _add_certify(sub)
    return p


def _add_certify(sub) -> None:
    """The ``certify`` command's parser, in the subcommands ``sub``."""
    ce = sub.add_parser("certify", help="a regulation's ABS tests (r13h: UN R13-H Annex 6)")
    ce.add_argument("regulation", choices=("r13h",), help="r13h: UN Regulation No 13-H, "
                    "Annex 6 and its Appendices 2 (utilisation of adhesion) and 3 "
                    "(differing adhesion)")
    ce.add_argument("--controller", default="slip_pid", metavar="KIND|FILE",
                    help="control.kind on every wheel (slip_pid, rule_based, bang_bang, ...; "
                         "default slip_pid), or a controller file (YAML holding a control: "
                         "block, e.g. {kind: fmu, params: {path: abs.fmu, ...}}, paths "
                         "relative to it)")
    ce.add_argument("--out", help="output folder (default runs/certify_r13h_<controller>/, "
                                  "a controller file's name: or stem)")
    ce.add_argument("--high", default="dry_asphalt", help="high-adhesion surface (default "
                                                          "dry_asphalt)")
    ce.add_argument("--low", default="snow", help="low-adhesion surface, peak mu <= 0.3 "
                                                  "(default snow)")
    ce.add_argument("--steering-ratio", type=float,
                    help="steering-wheel angle per road-wheel angle, for the split-adhesion "
                         "steering correction (default 16)")
    ce.add_argument("--vmax-kmh", type=float,
                    help="the vehicle's maximum speed, km/h: para 5.3.1's high speed is 0.8 "
                         "of it, capped at 120 (high adhesion) and 80 (low) (default 180)")
    ce.add_argument("--limit", action="append", metavar="KEY=VALUE",
                    help="replace one of the report's limits (repeatable), e.g. "
                         "epsilon_min=0.8 or brief_lock_s=0.1; the report lists the keys")
    ce.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                    help="override a field of every anti-lock run (repeatable), as brakesim "
                         "run --set, e.g. actuator.release_rate_limit_nmps=30000")
    ce.add_argument("--only", help="comma-separated subset of utilisation_high, "
                                   "utilisation_low, sudden, high_to_low, low_to_high, split")
    ce.add_argument("--quiet", action="store_true", help="no progress lines")
    ce.set_defaults(func=cmd_certify)


EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: the reader of the output went away


def main(argv: list[str] | None = None) -> int:
    try:
        code = _main(argv)
        sys.stdout.flush()  # here, so that a closed pipe is seen while it can be handled
        return code
    except BrokenPipeError:
        return _broken_pipe()


def _broken_pipe() -> int:
    """The reader of stdout went away: point stdout at devnull, so that flushing it at
    exit raises no second error (the Python docs' recipe for SIGPIPE), and exit 141."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (tests capture it): nothing to flush
        pass
    return EXIT_BROKEN_PIPE


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return args.func(args)
    except BrokenPipeError:
        raise
    except OutputWriteError as exc:  # during or after a run: the run failed
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except (ValueError, FileNotFoundError) as exc:  # ScenarioError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        if exc.filename is None:
            return _internal_error(exc, argv)
        print(f"error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        return _internal_error(exc, argv)


def _internal_error(exc: BaseException, argv: list[str] | None) -> int:
    """A bug: say so in two lines (the traceback too with ``BRAKESIM_DEBUG=1``)."""
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        traceback.print_exception(exc)
    command = shlex.join(["brakesim", *(sys.argv[1:] if argv is None else argv)])
    print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
    print(f"this is a bug in brakesim: please report it with the command line ({command})"
          f"; {DEBUG_ENV}=1 shows the traceback", file=sys.stderr)
    return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
