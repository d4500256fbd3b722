"""The ``hoprs`` command line: run the paper or a configuration file, plot and export a saved result.

argparse (standard library) rather than a CLI framework: the commands are few and flat, and the package then
needs nothing beyond numpy to run (click or typer would be a dependency for every user, for help texts
argparse writes as well). Exit codes: 0 success, 2 bad usage or bad input (arguments, configuration and
result files), 1 failure while working, 130 interrupted. An error is one line ``hoprs: error: ...`` on stderr;
``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import configfile, storage, tree_config
from ._hoprs import InfeasibleError, UndecidedError, __version__
from .config import Problem, Swarm, two_joint_from_mjcf
from .configfile import Config
from .planning import POLISHED_SWARM, optimize
from .progress import Progress
from .results import Result
from .tree_config import TreeConfig
from .tree_planning import TreeProblem, TreeResult

__all__ = ["main"]

RESULT = "result.npz"
CONFIG = "config.toml"
FIGURES = {
    "configuration": "fig2_configuration.png",
    "controls": "fig3_controls.png",
    "convergence": "convergence.png",
    "snapshots": "robot.png",
    "animation": "robot.gif",
}
#: A tree's figures: its joints' positions and theta, its joints' rates, a filmstrip and the animation.
TREE_FIGURES = {
    "configuration": "configuration.png",
    "controls": "controls.png",
    "snapshots": "robot.png",
    "animation": "robot.gif",
}


class UsageError(Exception):
    """Bad arguments or input files: exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _inputs(load: Callable[[], Any]) -> Any:
    """Runs ``load``; any failure is the user's input (exit 2), not a failure of the work."""
    try:
        return load()
    except (OSError, ValueError, TypeError, KeyError) as e:
        raise UsageError(str(e) if not isinstance(e, OSError) else f"{e.filename}: {e.strerror}") from e


def _nonnegative(text: str) -> int:
    value = int(text)
    if value < 0 or value >= 2**64:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^64 - 1], got {value}")
    return value


def _count(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 10_000:
        raise argparse.ArgumentTypeError(f"must be in [1, 10000], got {value}")
    return value


def _compare(args: argparse.Namespace) -> int:
    from . import compare

    mode = "polished" if args.polish else "raw methods, no polish"
    print(
        f"hoprs compare: Sec. 5 problem, spline N = {2 * args.harmonics + 2} against Fourier K = {args.harmonics} "
        f"(D = {4 * args.harmonics + 2} each), {args.seeds} seeds, {mode}",
        flush=True,
    )
    rows = compare.compare(seeds=args.seeds, harmonics=args.harmonics, polish=args.polish)
    print(compare.format_table(rows))
    if args.out is not None:
        print("wrote         " + str(compare.write_figure(rows, Path(args.out))))
    return 0


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text}")
    return value


def _solve(config: Config, progress: bool, source: str) -> Result:
    """Runs :func:`hoprs.optimize` on ``config`` with a progress bar on stderr. optimize() checks its
    keywords before any work and raises ValueError or TypeError naming one: a bad ``[run]`` table."""
    kwargs = config.optimize_kwargs()
    with Progress(config.swarm.iterations, enabled=None if progress else False) as bar:
        try:
            result = optimize(config.problem, config.swarm, callback=bar, **kwargs)
        except (InfeasibleError, UndecidedError):
            # A valid request that no motion within the robot's limits meets, or none was found for: a failure
            # of the plan (exit 1).
            raise
        except (ValueError, TypeError) as e:
            raise UsageError(f"{source}: [run] {e}") from e
        bar.close(len(result.history), float(result.history[-1]) if len(result.history) else None)
    return result


def write_figures(result: Result, out: Path) -> list[Path]:
    """Writes the four figures and the animation of ``result`` into the folder ``out``."""
    from . import animation, plotting

    out.mkdir(parents=True, exist_ok=True)
    return [
        plotting.save(plotting.configuration_figure(result), out / FIGURES["configuration"]),
        plotting.save(plotting.controls_figure(result), out / FIGURES["controls"]),
        plotting.save(plotting.convergence_figure(result), out / FIGURES["convergence"]),
        animation.write_snapshots(result, out / FIGURES["snapshots"]),
        animation.animate(result, out / FIGURES["animation"]),
    ]


def write_tree_figures(result: TreeResult, out: Path) -> list[Path]:
    """Writes the figures and the animation of a tree's plan ``result`` into the folder ``out``, every joint
    named."""
    from . import plotting, tree_animation, tree_plotting

    out.mkdir(parents=True, exist_ok=True)
    figures = tree_plotting.tree_figures(result)
    return [
        *(plotting.save(figures[name], out / TREE_FIGURES[name]) for name in ("configuration", "controls")),
        tree_animation.write_tree_snapshots(result, out / TREE_FIGURES["snapshots"]),
        tree_animation.animate_tree(result, out / TREE_FIGURES["animation"]),
    ]


def _report(config: Config, result: Result, out: Path | None, figures: bool) -> int:
    """Prints and saves the result; returns the exit code: 0 for a good plan, 1 with one line on stderr for
    one that is not (what it wrote is written all the same)."""
    print(result.summary())
    if out is not None:
        _write(config, result, out, figures)
    if result.ok:
        return 0
    print(f"hoprs: plan failed: {result.status_line}", file=sys.stderr)
    return 1


def _write(config: Config, result: Result, out: Path, figures: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    written = [result.save(out / RESULT)]
    header = f"re-runs the result in {RESULT} bit for bit: hoprs run {CONFIG}"
    used = Config(config.problem, config.swarm, {**config.optimize_kwargs(), "seed": result.seed})
    (out / CONFIG).write_text(configfile.dumps(used, header=header), encoding="utf-8")
    written.append(out / CONFIG)
    if figures:
        written += write_figures(result, out)
    print("wrote         " + "  ".join(str(p) for p in written))


def _config(args: argparse.Namespace) -> int:
    header = (
        "The paper's Sec. 5 experiment: edit and run with `hoprs run FILE [--seed N] [--out DIR]`.\n"
        '[run] takes seed, out = "DIR" (relative to this file) and the keywords of hoprs.optimize().'
    )
    sys.stdout.write(configfile.dumps(header=header))
    return 0


def _paper(args: argparse.Namespace) -> int:
    # The same run as hoprs.optimize(): the paper's swarm for the pure PSO, POLISHED_SWARM for the polish.
    swarm = Swarm() if args.pure else POLISHED_SWARM
    config = Config(swarm=swarm, run={"seed": args.seed, "polish": not args.pure})
    robot, problem, swarm = config.problem.two_joint_robot, config.problem, config.swarm
    method = "the paper's pure PSO" if args.pure else "swarms over the exact subspace, polished by SQP"
    print(
        f"hoprs paper: Sec. 5 of the paper (I = {robot.body_inertia:g}, m = {robot.leg_mass:g}, "
        f"d = {robot.upper_leg:g}; T = {problem.duration:g} s, N = {problem.intervals}; "
        f"{swarm.particles} particles x {swarm.iterations}; seed {args.seed}); {method}",
        flush=True,
    )
    out = None if args.out is None else Path(args.out)
    return _report(config, _solve(config, not args.no_progress, "paper"), out, figures=True)


def _plan_tree(problem: TreeProblem, kwargs: dict[str, Any], source: str) -> TreeResult:
    """Plans a tree's ``problem``; a keyword it refuses is the input's fault (exit 2), a target no motion within
    the ranges meets, or none was found for, a failure of the plan (exit 1)."""
    try:
        result = optimize(problem, **kwargs)
    except (InfeasibleError, UndecidedError):
        raise
    except (ValueError, TypeError) as e:
        raise UsageError(f"{source}: {e}") from e
    assert isinstance(result, TreeResult)
    return result


def _report_tree(config: TreeConfig, result: TreeResult, out: Path | None, figures: bool) -> int:
    """Prints a tree's plan and, with ``out``, saves it, the file that re-runs it and (``figures``) its
    figures."""
    print(result.summary())
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        written = [result.save(out / RESULT)]
        header = f"re-runs the result in {RESULT} bit for bit: hoprs run {CONFIG}"
        used = TreeConfig(config.mjcf, config.problem, {**config.optimize_kwargs()})
        (out / CONFIG).write_text(tree_config.dumps(used, header=header, folder=out), encoding="utf-8")
        written.append(out / CONFIG)
        if figures:
            written += write_tree_figures(result, out)
        print("wrote         " + "  ".join(str(p) for p in written))
    return 0


def _run_tree(args: argparse.Namespace) -> int:
    config: TreeConfig = _inputs(lambda: tree_config.load(args.config))
    if args.seed is not None:
        config = TreeConfig(config.mjcf, config.problem, {**config.run, "seed": args.seed})
    out = Path(args.out) if args.out is not None else config.out
    joints = config.problem.tree.joints
    print(f"hoprs run: {args.config} (a tree of {len(joints)} joints: {', '.join(joints)}; seed {config.seed})")
    result = _plan_tree(config.problem, config.optimize_kwargs(), f"{args.config}: [run]")
    return _report_tree(config, result, out, figures=args.plot)


def _run(args: argparse.Namespace) -> int:
    if _inputs(lambda: tree_config.is_tree_file(args.config)):
        return _run_tree(args)
    config: Config = _inputs(lambda: configfile.load(args.config))
    if args.seed is not None:
        config = Config(config.problem, config.swarm, {**config.run, "seed": args.seed})
    out = Path(args.out) if args.out is not None else config.out
    print(f"hoprs run: {args.config} (seed {config.seed})", flush=True)
    return _report(config, _solve(config, not args.no_progress, args.config), out, figures=args.plot)


def _load(path: str) -> Result | TreeResult:
    """A saved result: a tree's where the file holds one, a two-joint robot's otherwise."""
    if storage.stored_class(path) == TreeResult.__name__:
        tree: TreeResult = _inputs(lambda: TreeResult.load(path))
        return tree
    result: Result = _inputs(lambda: Result.load(path))
    return result


def _plot(args: argparse.Namespace) -> int:
    result = _load(args.result)
    out = Path(args.out) if args.out is not None else Path(args.result).parent
    paths = write_tree_figures(result, out) if isinstance(result, TreeResult) else write_figures(result, out)
    print("wrote " + "  ".join(str(p) for p in paths))
    return 0


def _export(args: argparse.Namespace) -> int:
    from . import export

    result = _load(args.result)
    if args.format == "csv" and args.rate is None:
        raise UsageError("--format csv needs --rate HZ")
    if args.rate is not None:
        steps, used = export.sample_rate(result.problem.duration, args.rate)
        if used != args.rate:
            print(
                f"hoprs: note: {args.rate:g} Hz does not divide T = {result.problem.duration:g} s into whole steps; "
                f"using {steps} steps, {used:.10g} Hz",
                file=sys.stderr,
            )
    text = export.to_csv(result, args.rate)[0] if args.format == "csv" else export.to_json(result, args.rate)
    if args.out is None:
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text, encoding="utf-8")
    return 0


_AXES = ("psi", "l", "theta")
_UNITS = ("rad", "m", "rad")


def _landings(joints: Sequence[str], units: Sequence[str], landed: Any, target: Any, errors: Any) -> None:
    """One line per joint and ``theta``: where MuJoCo landed it, the target and the error."""
    width = max(6, *(len(name) for name in joints))
    for name, unit, at, goal, error in zip(joints, units, landed, target, errors, strict=True):
        print(f"{name:<{width}} landed {at:+.9f}  target {goal:+.9f}  error {error:+.3e} {unit}")


def _replay_tree(result: TreeResult, mjcf: str, timestep: float | None, tolerance: float, source: str) -> int:
    """Flies a tree's plan in MuJoCo (:func:`hoprs.mujoco_tree.replay_tree`) and prints every joint's landing;
    exit 1 where one misses by more than ``tolerance``."""
    from .mujoco_tree import replay_tree

    run = _inputs(lambda: replay_tree(result.motion, mjcf, timestep=timestep))
    print(
        f"hoprs replay: {source} on {mjcf} (MuJoCo, {len(run.t) - 1} steps of {run.timestep:.3g} s, "
        f"{run.wall_time:.2f} s)"
    )
    names = (*run.joints, "theta")
    units = [*("m" if kind == "slide" else "rad" for kind in result.problem.tree.kinds), "rad"]
    _landings(names, units, run.q[-1], result.problem.values[1], run.landing_error)
    print(
        "servos tracked the plan within "
        + ", ".join(
            f"{error:.2e} {unit} ({name})"
            for name, unit, error in zip(run.joints, units, run.tracking_error, strict=False)
        )
    )
    worst = float(abs(run.landing_error).max())
    if worst <= tolerance:
        return 0
    name = names[int(abs(run.landing_error).argmax())]
    print(f"hoprs: replay missed the target: {name} by {worst:.3g} (tolerance {tolerance:g})", file=sys.stderr)
    return 1


def _replay(args: argparse.Namespace) -> int:
    from . import mjcf
    from .mujoco import replay

    result = _load(args.result)
    if isinstance(result, TreeResult):
        if args.hip is not None or args.leg is not None:
            raise UsageError("--hip and --leg name a two-joint robot's joints; a tree's plan names its own")
        return _replay_tree(result, args.mjcf, args.timestep, args.tolerance, args.result)
    model = _inputs(lambda: mjcf.load_model(args.mjcf))
    _inputs(lambda: mjcf.joints(model, hip=args.hip, leg=args.leg))
    run = _inputs(lambda: replay(result, model, hip=args.hip, leg=args.leg, timestep=args.timestep))
    steps = len(run.t) - 1
    print(
        f"hoprs replay: {args.result} on {args.mjcf} (MuJoCo, {steps} steps of {run.timestep:.3g} s, "
        f"{run.wall_time:.2f} s)"
    )
    _landings(_AXES, _UNITS, run.q[-1], run.target, run.landing_error)
    print(f"servos tracked the plan within {run.tracking_error[0]:.2e} rad (psi) and {run.tracking_error[1]:.2e} m (l)")
    worst = float(abs(run.landing_error).max())
    if worst <= args.tolerance:
        return 0
    axis = _AXES[int(abs(run.landing_error).argmax())]
    print(f"hoprs: replay missed the target: {axis} by {worst:.3g} (tolerance {args.tolerance:g})", file=sys.stderr)
    return 1


def _assignments(option: str, items: Sequence[str], names: Sequence[str]) -> dict[str, str]:
    """``JOINT=VALUE`` options as ``{JOINT: VALUE}``, every JOINT one of ``names`` and named once."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in names:
            raise UsageError(f"{option} {item}: expected JOINT=VALUE with JOINT one of {', '.join(names)}")
        if name in out:
            raise UsageError(f"{option} {item}: {name} is given twice")
        out[name] = value
    return out


def _numbers(option: str, items: Sequence[str], names: Sequence[str]) -> dict[str, float]:
    out = {}
    for name, value in _assignments(option, items, names).items():
        try:
            out[name] = float(value)
        except ValueError:
            raise UsageError(f"{option} {name}={value}: VALUE must be a number") from None
        if not math.isfinite(out[name]):
            raise UsageError(f"{option} {name}={value}: VALUE must be finite")
    return out


def _tree_ranges(args: argparse.Namespace, tree: Any) -> Any:
    """The ranges of ``hoprs tree``: the tree's own (or none with ``--no-ranges``), each ``--range`` replacing
    one joint's."""
    base = (None,) * len(tree.joints) if args.no_ranges else tree.ranges or (None,) * len(tree.joints)
    ranges = dict(zip(tree.joints, base, strict=True))
    for name, value in _assignments("--range", args.range, tree.joints).items():
        if value == "none":
            ranges[name] = None
            continue
        parts = value.split(":")
        try:
            low, high = (float(v) for v in parts)
        except ValueError:
            raise UsageError(f"--range {name}={value}: expected JOINT=LOW:HIGH (numbers) or JOINT=none") from None
        ranges[name] = (low, high)
    return ranges


def _tree(args: argparse.Namespace) -> int:
    from .tree import PlanarTree

    tree: PlanarTree = _inputs(lambda: PlanarTree.from_mjcf(args.mjcf))
    names = (*tree.joints, "theta")
    start = {name: 0.0 for name in names} | _numbers("--start", args.start, names)
    target = start | _numbers("--target", args.target, names)
    ranges = _tree_ranges(args, tree)
    problem: TreeProblem = _inputs(
        lambda: TreeProblem(
            tree,
            target=target,
            start=start,
            duration=args.duration,
            intervals=args.intervals,
            momentum=args.momentum,
            ranges=ranges,
            speed=_numbers("--speed", args.speed, tree.joints) or None,
            acceleration=_numbers("--acceleration", args.acceleration, tree.joints) or None,
        )
    )
    print(
        f"hoprs tree: {args.mjcf} ({len(tree.joints)} joints: {', '.join(tree.joints)}; T = {problem.duration:g} s, "
        f"N = {problem.intervals}; seed {args.seed})"
    )
    result = _plan_tree(problem, {"seed": args.seed}, "hoprs tree")
    config = TreeConfig(Path(args.mjcf), problem, {"seed": args.seed})
    code = _report_tree(config, result, None if args.out is None else Path(args.out), figures=args.plot)
    if args.replay:
        code = max(code, _replay_tree(result, args.mjcf, args.timestep, args.tolerance, "the plan"))
    return code


def _fly(args: argparse.Namespace) -> int:
    import dataclasses

    from . import mjcf
    from .mujoco import fly
    from .plotting import flight_figure, save
    from .replan import Replanner

    model = _inputs(lambda: mjcf.load_model(args.mjcf))
    truth = _inputs(lambda: two_joint_from_mjcf(model, hip=args.hip, leg=args.leg))
    scale = 1.0 + args.mass_error
    if scale <= 0:
        raise UsageError(f"--mass-error must be > -1, got {args.mass_error}")
    body = None if truth.body_mass is None else truth.body_mass * scale
    planned_for = dataclasses.replace(truth, body_mass=body, thigh_mass=truth.thigh_mass * scale)
    problem = _inputs(lambda: Problem(robot=planned_for, duration=args.duration, target=tuple(args.target)))
    believed = args.servo_lag if args.believed_lag is None else args.believed_lag
    replanner = _inputs(lambda: Replanner(problem, rate=args.rate, budget=args.budget, servo_lag=believed))
    flight = _inputs(
        lambda: fly(
            model,
            replanner,
            body_rate=args.body_rate,
            servo_lag=args.servo_lag,
            noise=args.noise,
            seed=args.seed,
            hip=args.hip,
            leg=args.leg,
        )
    )
    steps = len(flight.t) - 1
    print(
        f"hoprs fly: {args.mjcf}, planned with body and thigh masses x {scale:g}, body rate {args.body_rate:g} "
        f"rad/s at takeoff, servo lag {args.servo_lag:g} s (believed {believed:g} s), noise {args.noise:g} "
        f"(MuJoCo, {steps} steps of "
        f"{flight.timestep:.3g} s, replans at {args.rate:g} Hz, {flight.wall_time:.1f} s)"
    )
    for name, errors in (("open loop", flight.open_loop_error), ("closed loop", flight.landing_error)):
        print(
            f"{name:<12} psi {errors[0]:+.2e} rad  l {errors[1]:+.2e} m  theta {errors[2]:+.2e} rad "
            f"({math.degrees(errors[2]):+.4f} deg)"
        )
    counts: dict[str, int] = {}
    for tick in flight.log:
        kind = tick.status.split(":")[0]
        counts[kind] = counts.get(kind, 0) + 1
    told = ", ".join(f"{n} {kind}" for kind, n in counts.items())
    print(
        f"{len(flight.log)} ticks: {told}; servos tracked within {flight.tracking_error[0]:.1e} rad, "
        f"{flight.tracking_error[1]:.1e} m"
    )
    times = [tick.replan_time for tick in flight.log if tick.replanned]
    if times:
        print(f"wall time    replans median {1e3 * float(np.median(times)):.3f} ms, longest {1e3 * max(times):.3f} ms")
    if args.out is not None:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        path = save(flight_figure(flight), out / "flight.png")
        print(f"wrote {path}")
    return 0


def _hop(args: argparse.Namespace) -> int:
    from .mujoco_hop import hop

    run = _inputs(
        lambda: hop(
            args.mjcf,
            hops=args.hops,
            speed=args.speed,
            push=args.push,
            takeoff_speed=args.takeoff_speed,
            rate=args.rate,
            replan=not args.no_replan,
            mass_error=args.mass_error,
            servo_lag=args.servo_lag,
            believed_lag=args.believed_lag,
        )
    )
    loop = "flown open loop" if args.no_replan else f"replanned at {args.rate:g} Hz"
    servos = (
        f"servos lagging {run.servo_lag:g} s (believed {run.believed_lag:g} s)" if run.servo_lag else "ideal motors"
    )
    print(
        f"hoprs hop: {args.mjcf}, {args.hops} hops asked at {args.speed:+g} m/s (pushed at {args.push:+g} m/s), "
        f"takeoff at {args.takeoff_speed:g} m/s, planned with body and thigh masses x {1 + args.mass_error:g}, "
        f"{servos}, each flight {loop} (MuJoCo, steps of {run.timestep:.3g} s, {run.wall_time:.1f} s)"
    )
    print(run.table())
    print(run.describe())
    if args.out is not None:
        from .hop_plotting import hops_figure
        from .plotting import save

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        print(f"wrote {save(hops_figure(run), out / 'hops.png')}")
    return 0 if run.fell is None else 1


def _grid(specs: list[str], target: tuple[float, ...]) -> Any:
    """The targets of ``--grid AXIS=LOW:HIGH:COUNT`` options (the axes not named stay at the study's target),
    as an ``(M, 3)`` array of every combination."""
    import numpy as np

    axes: list[Any] = [np.array([v]) for v in target]
    for spec in specs:
        name, _, values = spec.partition("=")
        parts = values.split(":")
        if name not in _AXES or len(parts) != 3:
            raise UsageError(f"--grid {spec}: expected AXIS=LOW:HIGH:COUNT with AXIS one of psi, l, theta")
        try:
            low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise UsageError(f"--grid {spec}: LOW and HIGH must be numbers and COUNT an integer") from None
        if count < 1 or count > 1_000_000 or not (np.isfinite(low) and np.isfinite(high)):
            raise UsageError(f"--grid {spec}: COUNT must be in [1, 1000000] and the bounds finite")
        axes[_AXES.index(name)] = np.linspace(low, high, count)
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


def _library_build(args: argparse.Namespace) -> int:
    from .library import Library

    config: Config = _inputs(lambda: configfile.load(args.config))
    targets = _grid(args.grid, config.problem.target)
    print(f"hoprs library build: {args.config}, {len(targets)} cells", flush=True)
    with Progress(len(targets), enabled=None if not args.no_progress else False) as bar:
        library = Library.build(
            config.problem, targets, swarm=config.swarm, seed=config.seed, callback=lambda done, _: bar(done, 0.0)
        )
        bar.close(len(targets), None)
    out = library.save(Path(args.out))
    print(f"{library!r} in {library.build_time:.2f} s; wrote {out}")
    return 0 if library.ok.all() else 1


def _library_plan(args: argparse.Namespace) -> int:
    from .library import Library

    library: Library = _inputs(lambda: Library.load(args.library))
    result = library.plan(args.target)
    how = {"polished": "warm-started from the library", None: "a cold plan"}.get(result.warm_start, "a cold plan")
    print(f"hoprs library plan: {args.library} ({library!r}), {how}")
    print(result.summary())
    if args.out is not None:
        print(f"wrote         {result.save(Path(args.out))}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hoprs", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser.add_argument("--version", action="version", version=f"hoprs {__version__}")
    common = _Parser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, run: Callable[[argparse.Namespace], int], text: str) -> argparse.ArgumentParser:
        sub = commands.add_parser(name, help=text, description=text, parents=[common])
        sub.set_defaults(run=run)
        return sub

    command("config", _config, "print the paper's configuration as a TOML file to start from")
    paper = command("paper", _paper, "run the paper's Sec. 5 experiment; with --out also save and plot it")
    paper.add_argument("--seed", type=_nonnegative, default=0, help="seed of the swarm (default 0)")
    paper.add_argument("--out", metavar="DIR", help="write the result, its configuration, figures and GIF here")
    paper.add_argument(
        "--pure", action="store_true", help="the paper's own method: one swarm, no polish (default: hoprs's polish)"
    )
    run = command("run", _run, "run a TOML configuration file (see hoprs config)")
    run.add_argument("config", metavar="CONFIG.toml")
    run.add_argument("--seed", type=_nonnegative, help="seed of the swarm (overrides [run] seed)")
    run.add_argument("--out", metavar="DIR", help="write the result and its configuration here (overrides [run] out)")
    run.add_argument("--plot", action="store_true", help="also write the figures and the GIF into the output folder")
    for sub in (paper, run):
        sub.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    compare = command("compare", _compare, "spline against Fourier controls, PSO against BFGS and GA, over seeds")
    compare.add_argument("--seeds", type=_count, default=30, help="seeds per basis and method (default 30)")
    compare.add_argument("--harmonics", type=_count, default=2, help="Fourier harmonics K; splines get N = 2K + 2")
    compare.add_argument("--polish", action="store_true", help="polish every run (default: the raw methods)")
    compare.add_argument("--out", metavar="DIR", help="write the figure overlaying the best control laws here")
    library = commands.add_parser(
        "library", help="motion libraries: build one over a grid of targets, plan from one", parents=[common]
    )
    actions = library.add_subparsers(dest="action", required=True, metavar="ACTION")
    build = actions.add_parser("build", help="solve a study over a grid of targets by continuation", parents=[common])
    build.set_defaults(run=_library_build)
    build.add_argument("config", metavar="CONFIG.toml")
    build.add_argument(
        "--grid", action="append", default=[], metavar="AXIS=LOW:HIGH:COUNT", help="an axis of targets (repeat)"
    )
    build.add_argument("--out", metavar="LIB.npz", required=True, help="the library file to write")
    build.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    plan = actions.add_parser("plan", help="plan one target from a library", parents=[common])
    plan.set_defaults(run=_library_plan)
    plan.add_argument("library", metavar="LIB.npz")
    plan.add_argument("--target", type=float, nargs=3, required=True, metavar=("PSI", "L", "THETA"))
    plan.add_argument("--out", metavar="RESULT.npz", help="save the result")
    plot = command("plot", _plot, "write the figures and the GIF of a saved result")
    plot.add_argument("result", metavar="RESULT", help=f"a saved result ({RESULT})")
    plot.add_argument("--out", metavar="DIR", help="folder of the figures (default: the result's folder)")
    export = command("export", _export, "export a saved result's control law for a motor controller")
    export.add_argument("result", metavar="RESULT", help=f"a saved result ({RESULT})")
    export.add_argument("--rate", type=_positive, metavar="HZ", help="samples per second (csv: required)")
    export.add_argument("--format", choices=("csv", "json"), default="csv", help="csv samples or json pieces")
    export.add_argument("--out", metavar="FILE", help="output file (default: stdout)")
    planar = command("tree", _tree, "plan a planar tree's motion (any joints, read from MJCF), joints by name")
    planar.add_argument("mjcf", metavar="ROBOT.xml", help="the tree (see hoprs.PlanarTree.from_mjcf)")
    planar.add_argument(
        "--target", nargs="+", required=True, metavar="JOINT=VALUE", help="ends [rad, m]; one not named keeps its start"
    )
    planar.add_argument("--start", nargs="+", default=[], metavar="JOINT=VALUE", help="starts (default: all zero)")
    planar.add_argument("--duration", type=_positive, default=0.5, metavar="S", help="the flight [s] (default 0.5)")
    planar.add_argument("--intervals", type=int, default=5, metavar="N", help="knot intervals, >= 3 (default 5)")
    planar.add_argument("--momentum", type=float, default=0.0, metavar="L0", help="about the centre of mass [kg m^2/s]")
    planar.add_argument(
        "--range", action="append", default=[], metavar="JOINT=LOW:HIGH", help="a joint's range, or JOINT=none (repeat)"
    )
    planar.add_argument("--no-ranges", action="store_true", help="ignore the MJCF ranges (--range still applies)")
    planar.add_argument(
        "--speed", nargs="+", default=[], metavar="JOINT=BOUND", help="|u| <= BOUND at every instant [rad/s, m/s]"
    )
    planar.add_argument(
        "--acceleration", nargs="+", default=[], metavar="JOINT=BOUND", help="|du/dt| <= BOUND [rad/s^2, m/s^2]"
    )
    planar.add_argument("--seed", type=_nonnegative, default=0, help="seed of the search (default 0)")
    planar.add_argument("--out", metavar="DIR", help="write the result and the TOML file that re-runs it here")
    planar.add_argument("--plot", action="store_true", help="also write the figures and the GIF into the output folder")
    planar.add_argument("--replay", action="store_true", help="also fly the plan in MuJoCo; exit 1 if it misses")
    replay = command("replay", _replay, "execute a saved result in MuJoCo on an MJCF robot; exit 1 if it misses")
    replay.add_argument("result", metavar="RESULT", help=f"a saved result ({RESULT}, a tree's too)")
    replay.add_argument("--mjcf", metavar="ROBOT.xml", required=True, help="the robot (see hoprs.Robot.from_mjcf)")
    replay.add_argument("--hip", metavar="JOINT", help="the hip's hinge (default: the only hinge below the root)")
    replay.add_argument("--leg", metavar="JOINT", help="the leg's slide (default: the only slide below the root)")
    replay.add_argument("--timestep", type=_positive, metavar="S", help="MuJoCo's step (default: the model's)")
    for sub in (replay, planar):
        if sub is planar:
            sub.add_argument("--timestep", type=_positive, metavar="S", help="MuJoCo's step (default: the model's)")
        sub.add_argument(
            "--tolerance",
            type=_positive,
            default=1e-4,
            metavar="TOL",
            help="largest landing error in any of psi, l, theta (a tree: any joint or theta) [rad, m] that counts "
            "as landed (default 1e-4)",
        )
    flying = command(
        "fly", _fly, "fly a plan in MuJoCo with a replanner in the loop, beside the same plan flown open loop"
    )
    flying.add_argument("mjcf", metavar="ROBOT.xml", help="the robot (see hoprs.Robot.from_mjcf)")
    flying.add_argument(
        "--target", type=float, nargs=3, metavar=("PSI", "L", "THETA"), default=[-math.pi / 4, 0.25, math.pi / 12]
    )
    flying.add_argument("--duration", type=_positive, default=5.0, metavar="S", help="the flight [s] (default 5)")
    flying.add_argument("--body-rate", type=float, default=0.0, metavar="RAD/S", help="at takeoff, not planned for")
    flying.add_argument(
        "--mass-error", type=float, default=0.0, metavar="E", help="plan for body and thigh masses x (1 + E)"
    )
    flying.add_argument("--servo-lag", type=float, default=0.0, metavar="S", help="first-order lag of the servos")
    flying.add_argument(
        "--believed-lag",
        type=float,
        metavar="S",
        help="the lag the replanner leads the servos by, then fits (default: --servo-lag)",
    )
    flying.add_argument("--noise", type=float, default=0.0, metavar="SD", help="sensor noise (rad, m, per s)")
    flying.add_argument("--seed", type=_nonnegative, default=0, help="the noise's seed")
    flying.add_argument("--rate", type=_positive, default=200.0, metavar="HZ", help="replans per second")
    flying.add_argument(
        "--budget", type=_positive, metavar="S", help="time a replan may take (default: no limit in a simulation)"
    )
    flying.add_argument("--hip", metavar="JOINT", help="the hip's hinge (default: the only hinge below the root)")
    flying.add_argument("--leg", metavar="JOINT", help="the leg's slide (default: the only slide below the root)")
    flying.add_argument("--out", metavar="DIR", help="write the figure flight.png here")
    hopping = command(
        "hop", _hop, "hop a springy-legged hopper in MuJoCo, every flight planned by hoprs; exit 1 if it falls"
    )
    hopping.add_argument("mjcf", metavar="HOPPER.xml", help="the hopper (see hoprs.mujoco_hop)")
    hopping.add_argument("--hops", type=_count, default=20, help="hops to fly (default 20)")
    hopping.add_argument("--speed", type=float, default=0.0, metavar="M/S", help="forward speed asked (default 0)")
    hopping.add_argument("--push", type=float, default=0.0, metavar="M/S", help="forward speed at the start drop")
    hopping.add_argument(
        "--takeoff-speed", type=_positive, default=1.6, metavar="M/S", help="vertical speed of each takeoff"
    )
    hopping.add_argument("--rate", type=_positive, default=200.0, metavar="HZ", help="replans per second")
    hopping.add_argument("--no-replan", action="store_true", help="fly each flight's first plan open loop")
    hopping.add_argument(
        "--mass-error", type=float, default=0.0, metavar="E", help="plan for body and thigh masses x (1 + E)"
    )
    hopping.add_argument(
        "--servo-lag", type=float, default=0.0, metavar="S", help="first-order lag of the servos in flight (default 0)"
    )
    hopping.add_argument(
        "--believed-lag",
        type=float,
        metavar="S",
        help="the lag the replanner leads the servos by, then fits (default: --servo-lag)",
    )
    hopping.add_argument("--out", metavar="DIR", help="write the figure hops.png here")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit code (0 success, 2 bad usage or input, 1 failure,
    130 interrupted)."""
    args = _parser().parse_args(argv)
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("hoprs: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        code = 2 if isinstance(e, (UsageError, configfile.ConfigError)) else 1
        if args.debug:
            traceback.print_exc()
        plain = (UsageError, configfile.ConfigError, ImportError, OSError, InfeasibleError, UndecidedError)
        message = str(e) if isinstance(e, plain) else f"{type(e).__name__}: {e}"
        print(f"hoprs: error: {message}", file=sys.stderr)
        return code
