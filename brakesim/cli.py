"""The ``brakesim`` command: run, validate, list, compare, analyze, sweep.

Thin on purpose: parse the arguments, load the scenario, call the library, print.
Exit status 0 on success, 1 when a run did not finish ``ok``, 2 on bad input, 130 when
interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brakesim.scenario import find_scenario, load_scenario, scenario_dirs


def _find(name: str) -> Path:
    """``find_scenario``, saying so when the repository's ``scenarios/...`` path is not in
    this folder and the shipped file is used instead."""
    path = find_scenario(name)
    if Path(name).parts[:1] == ("scenarios",) and not Path(name).exists() and path.is_file():
        print(f"{name}: not in this folder; using the shipped {path}", file=sys.stderr)
    return path

def cmd_run(args: argparse.Namespace) -> int:
    from brakesim.runner import format_summary, run_scenario

    _say_if_compiling(args)
    worst = 0
    for name in args.scenario:
        s = load_scenario(_find(name), args.set or ())
        out = Path(args.out) if args.out else Path("runs") / s.name
        if args.out and len(args.scenario) > 1:
            out = Path(args.out) / s.name
        run = run_scenario(s, out, progress=not args.quiet, outputs=True)
        summary = run.summary
        print(format_summary(summary))
        if summary.get("engine") == "python":
            print(f"  ran in the Python loop: {summary.get('engine_reason') or 'no reason given'}")
        print(f"  outputs in {out}/")
        if summary["status"] == "interrupted":
            return 130
        if summary["status"] != "ok":
            print(f"error: {s.name}: run {summary['status']}: {summary['message']}",
                  file=sys.stderr)
            worst = 1
    return worst


def _say_if_compiling(args: argparse.Namespace) -> None:
    """A note on stderr when the compiled stepping loop is not in numba's cache yet."""
    if getattr(args, "quiet", False):
        return
    from brakesim.core import loop, mujoco_c

    if mujoco_c.available() and not loop.compiled_on_disk():
        print("compiling brakesim's stepping loop (once after an install, 10-20 s) ...",
              file=sys.stderr, flush=True)


def cmd_validate(args: argparse.Namespace) -> int:
    from brakesim.runner import prepare

    bad = 0
    for name in args.scenario:
        try:
            s = load_scenario(_find(name), args.set or ())
            prepare(s)
            print(f"{name}: ok ({s.model}, {s.initial_speed_mps * 3.6:.0f} km/h, "
                  f"{s.road.surface}, control {s.control.kind})")
        except (ValueError, FileNotFoundError) as exc:  # ScenarioError is a ValueError
            print(f"error: {exc}", file=sys.stderr)
            bad = 2
    return bad


def cmd_list(args: argparse.Namespace) -> int:
    import yaml

    from brakesim.scenario import controller_kinds
    from brakesim.tyre import SURFACES, peak_mu
    from brakesim.vehicle import MODEL_NAMES, models_dir

    print("scenarios:")
    seen = set()
    for d in scenario_dirs():
        for p in sorted(d.glob("*.yaml")):
            if p.name in seen:
                continue
            seen.add(p.name)
            try:
                desc = (yaml.safe_load(p.read_text()) or {}).get("description", "")
            except yaml.YAMLError:
                desc = "(unreadable)"
            print(f"  {p.stem:<32} {desc}")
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


def cmd_compare(args: argparse.Namespace) -> int:
    from brakesim.compare import compare

    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="brakesim",
        description="MuJoCo-based braking simulator for ABS and wheel-slip control design.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run scenario files and write their outputs")
    r.add_argument("scenario", nargs="+", help="scenario YAML file(s) or shipped names")
    r.add_argument("--out", help="output folder (default runs/<scenario name>/)")
    r.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                   help="override a scenario field, e.g. --set road.surface=snow")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("validate", help="check scenario files without running them")
    v.add_argument("scenario", nargs="+")
    v.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
    v.set_defaults(func=cmd_validate)

    ls = sub.add_parser("list", help="shipped scenarios, models, surfaces and controllers")
    ls.set_defaults(func=cmd_list)

    c = sub.add_parser("compare", help="run one manoeuvre with several controllers")
    c.add_argument("scenario", nargs="+")
    c.add_argument("--controllers", default="none,slip_pid,rule_based",
                   help="comma-separated controller kinds (default none,slip_pid,rule_based)")
    c.add_argument("--out", default=None, help="folder for compare.png and compare.json")
    c.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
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
    sw.add_argument("--quiet", action="store_true")
    sw.add_argument("--engine", choices=("compiled", "per_point"), default="compiled",
                    help="how local workers run the points (default compiled: cached "
                         "scenarios and vehicles, the compiled loop; per_point: each point "
                         "built from the files; the rows are the same)")
    sw.set_defaults(func=cmd_sweep)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as exc:  # ScenarioError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
