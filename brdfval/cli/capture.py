"""``brdfval gonio-sim`` and ``brdfval capture plan|run|resume``: measuring on a goniometer (Section 3)."""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
from collections.abc import Iterator

from brdfval.cli import add_command
from brdfval.cli._arguments import (
    fraction,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    reflectance,
)

__all__ = ["register"]


def fault_spec(text: str) -> str:
    """``--faults``: KIND=RATE (a probability in [0, 1]) or KIND@COMMAND (a command count >= 0)."""
    import math

    from brdfval.capture.sim import Faults
    from brdfval.errors import BRDFValueError

    try:
        faults = Faults.parse(text)
    except BRDFValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    for kind, rate in faults.rates.items():
        if not (math.isfinite(rate) and 0.0 <= rate <= 1.0):
            raise argparse.ArgumentTypeError(f"fault rate {kind}={rate:g} is not a probability in [0, 1]")
    for kind, commands in faults.at.items():
        if any(c < 0 for c in commands):
            raise argparse.ArgumentTypeError(f"fault {kind}@{min(commands)}: a command count is >= 0")
    return text


def _rig(path: str | None):
    from brdfval.capture.rig import Rig

    return Rig.from_file(path) if path else Rig.default()


def _material(spec: str | None):
    from pathlib import Path

    from brdfval.capture.sim import builtin_material
    from brdfval.data.formats import read_brdf
    from brdfval.errors import BRDFPathError, BRDFValError

    if spec and Path(spec).exists():
        return read_brdf(spec, clamp_negatives=True)
    if not spec:
        return builtin_material()
    try:
        return builtin_material(spec)
    except BRDFValError as exc:
        if Path(spec).suffix or "/" in spec:  # meant as a file: say that it is not there
            raise BRDFPathError(spec, f"no such file (and {exc})") from exc
        raise


def _gonio_sim(args: argparse.Namespace) -> int:
    from brdfval.capture.sim import Faults, GonioSimulator

    sim = GonioSimulator(
        _material(args.material),
        _rig(args.rig),
        dialect=args.dialect,
        faults=Faults.parse(args.faults, seed=args.seed),
        seed=args.seed,
        drift_per_hour=args.drift,
        grbl_axes=args.grbl_axes,
    )
    sim.start()
    info = {
        "port": sim.port,
        "camera_port": sim.camera_port,
        "url": sim.url,
        "dialect": sim.dialect,
        "material": sim.material.name,
    }
    print(
        json.dumps(info)
        if args.json
        else f"gonio-sim ({sim.dialect}, material {sim.material.name})\n"
        f"  motion + light port: {sim.port}\n  camera port:         {sim.camera_port}\n"
        f"  in-process URL:      {sim.url}  (for clients in this Python process)\n"
        f"  connect with: brdfval capture run --port {sim.port} --camera-port {sim.camera_port} "
        f"--dialect {sim.dialect}{' --reset-wait 0' if sim.dialect == 'grbl' else ''} ...\n"
        "  Ctrl-C or end of input stops it.",
        flush=True,
    )
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())

    def watch_stdin() -> None:
        try:
            sys.stdin.read()
        except (OSError, ValueError):
            return
        done.set()

    if not args.no_stdin:
        threading.Thread(target=watch_stdin, daemon=True).start()
    try:
        while not done.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    sim.stop()
    print(
        f"gonio-sim: stopped; virtual clock {sim.clock.now / 3600:.3f} h, {sim.commands} commands, "
        f"faults injected {sum(sim.counts.values())}",
        flush=True,
    )
    return 0


def _plan(args: argparse.Namespace) -> int:
    from brdfval.capture.planner import make_plan, write_plan
    from brdfval.data.formats import read_pattern

    rig = _rig(args.rig)
    if args.pattern:
        pattern = read_pattern(args.pattern)
        if pattern.count == 0:
            from brdfval.errors import BRDFFormatError

            raise BRDFFormatError(args.pattern, "has no samples: nothing to plan")
        params = pattern.parameters or {}
        if params.get("aligned") and "rotation_steps" not in params:
            import warnings

            # global's pattern is the database's, in the frame its materials were turned into
            # (brdfval.sampling.global_pattern): offline, the query's 48 alignment-slice values turn
            # it onto the query first (pattern_for_query); measured as it is, it fits a specimen
            # only when that lies as the alignment template does
            warnings.warn(
                f"{args.pattern}: this {pattern.method} pattern is in the database's aligned frame, not "
                "turned onto a specimen (Section 5); its samples are measured where they lie, which "
                "matches the method only for a specimen whose anisotropy axis lies as the alignment "
                "template's (brdfval.sampling.global_pattern.pattern_for_query turns it from the 48 "
                "alignment-slice values)",
                UserWarning,
                stacklevel=1,
            )
        plan = make_plan(rig, pattern, optimise=not args.no_optimise)
    else:
        plan = make_plan(rig, kind="bonn" if args.bonn else "full", optimise=not args.no_optimise)
    write_plan(plan, args.out)
    e = plan.estimate
    print(
        f"{args.out}: {plan.count} samples ({plan.kind}, {plan.method}), {e['nudged']} nudged out of the "
        f"forbidden zone\n  estimated duration {e['planned_s'] / 3600:.2f} h planned vs "
        f"{e['naive_s'] / 3600:.2f} h in the pattern's order (moves {e['planned_moves_s'] / 3600:.2f} h vs "
        f"{e['naive_moves_s'] / 3600:.2f} h, "
        f"captures {plan.count * plan.capture_s / 3600:.2f} h)"
    )
    if "sweep_s" in e:
        print(f"  its {e['sweeps']} slices as continuous sweeps ({e['swept_samples']} samples on them, the "
              f"pattern's others point by point): {e['sweep_s'] / 3600:.2f} h against "
              f"{e['sweep_points_s'] / 3600:.2f} h point by point ({100 * e['sweep_saving']:.0f} % saved; "
              f"up to {e['sweep_smear_deg']:.1f} deg of motion in the longest exposure); the axial slices "
              f"swept, the diagonal ones point by point: {e['sweep_axial_only_s'] / 3600:.2f} h "
              f"({100 * e['sweep_axial_only_saving']:.0f} % saved)")
    return 0


def _simulator(port: str | None):
    """The in-process simulator a ``sim://`` port names, or None."""
    from brdfval.capture.sim import registry

    return registry.get(port.split("://", 1)[1]) if str(port).startswith("sim://") else None


def _check_camera(args: argparse.Namespace) -> None:
    """Refuse a run without a camera before its folder is locked (and so created)."""
    if not args.camera_port and _simulator(args.port) is None:
        from brdfval.errors import BRDFValueError

        raise BRDFValueError("no camera: give --camera-port (the simulator's camera pty) or a sim:// port")


def _connect(args: argparse.Namespace, rig):
    """The instrument: drivers on ``--port``, the camera on ``--camera-port`` or, for a ``sim://``
    port, the in-process simulator's own (whose clock then goes into the summary)."""
    from brdfval.capture.run import connect
    from brdfval.capture.sim import RemoteSimCamera, SimulatedCamera

    _check_camera(args)
    clock = None
    reset_wait = args.reset_wait
    sim = _simulator(args.port)
    if args.camera_port:
        camera = RemoteSimCamera(args.camera_port)
    else:
        camera, clock = SimulatedCamera(sim), (lambda: sim.clock.now)
        reset_wait = 0.0  # the in-process simulator's line has no auto-reset
    return connect(
        args.port,
        rig,
        dialect=args.dialect,
        camera=camera,
        light_port=args.light_port,
        timeout=args.timeout,
        motion_timeout_s=args.motion_timeout,
        reset_wait_s=reset_wait,
        clock=clock,
        description={"camera_port": args.camera_port},
    )


def _report(result) -> None:
    s = result.summary
    table = f"table {result.run_dir / 'table.bin'}" if result.table is not None else "no table"
    print(
        f"{result.run_dir}: {s['samples']} samples, {table} ({s['units']}); "
        f"instrument time {s['instrument_time_s'] / 3600:.2f} h, wall {s['wall_s']:.1f} s, "
        f"{s['segments']} segment(s), {len(s['recoveries'])} recoveries"
    )
    if s.get("open_loop_axes"):
        print(
            f"  readback open loop on {', '.join(s['open_loop_axes'])}: lost steps there cannot be seen "
            "or recovered (summary.json, readback_note)"
        )
    sweeps = s.get("sweeps")
    if sweeps:
        how = (f"as continuous sweeps, {sweeps['nodes_on_the_fly']} nodes captured on the fly (up to "
               f"{sweeps['largest_smear_deg']:.2f} deg of axis travel in one exposure)"
               if sweeps["mode"] == "sweeps" else f"point by point: {sweeps['reason']}")
        print(f"  {sweeps['slices']} slices measured {how}; {s.get('swept_extra_samples', 0)} swept nodes "
              "outside the plan in samples.npz")
    for check in s.get("checks", []):
        print(f"  check: {check}")


@contextlib.contextmanager
def _run_folder(out: str, command: str) -> Iterator[None]:
    """Hold the lock of a run folder for the block (taken before the port is opened).

    A new run's folder is checked first (`brdfval.capture.run.check_run_folder`), so that a
    refused folder is not given a lock file; a folder this command created and that still holds
    nothing but its lock when the block fails (a controller that did not answer) is removed
    again. A Ctrl-C says how to continue once the journal exists.
    """
    from pathlib import Path

    from brdfval.capture.journal import JOURNAL_NAME
    from brdfval.capture.run import check_run_folder
    from brdfval.data.formats._lock import LOCK_NAME, folder_lock

    folder = Path(out)
    new = command.endswith(" run")
    if new:
        check_run_folder(folder)
    made = [f for f in (folder, *folder.parents) if not f.exists()]  # what the lock will create
    with folder_lock(folder, command):
        try:
            yield
        except KeyboardInterrupt:
            if (folder / JOURNAL_NAME).exists():
                print(f"brdfval capture: stopped; the journal in {folder} holds every sample measured: "
                      f"continue with `brdfval capture resume {folder}`", file=sys.stderr)
            raise
        except BaseException:
            if made and {p.name for p in folder.iterdir()} <= {LOCK_NAME}:
                with contextlib.suppress(OSError):
                    (folder / LOCK_NAME).unlink()
                    for f in made:  # the folder, then the parents made for it (rmdir: only if empty)
                        f.rmdir()
            raise


def _live_source(spec: dict | None):
    """A live method's sample source from its run.json description (None: the plan's samples)."""
    if not spec:
        return None
    from brdfval.sampling.registry import sample_source

    return sample_source(spec["method"], int(spec["count"]), spec.get("db"), spec.get("exclude"))


def _run(args: argparse.Namespace) -> int:
    from brdfval.capture.planner import read_plan
    from brdfval.capture.run import run_capture

    plan = read_plan(args.plan)
    live = (
        {"method": args.live, "count": args.count, "db": args.db, "exclude": args.exclude}
        if args.live
        else None
    )
    if live and not args.count:
        from brdfval.errors import BRDFValueError

        raise BRDFValueError("--live needs --count (the number of samples the method may take)")
    source = _live_source(live)
    _check_camera(args)
    with _run_folder(args.out, "brdfval capture run"):  # before the port is opened
        inst = _connect(args, plan.rig)
        try:
            result = run_capture(
                plan,
                inst,
                args.out,
                progress=not args.quiet,
                white_reflectance=args.white_reflectance,
                plan_path=args.plan,
                assemble=not args.no_table,
                source=source,
                extra={"live": live},
                sweeps=not args.no_sweeps,
            )
        finally:
            inst.close()
    _report(result)
    return 0


def _resume(args: argparse.Namespace) -> int:
    from pathlib import Path

    from brdfval.capture.instrument import InstrumentDisconnected
    from brdfval.capture.planner import read_plan
    from brdfval.capture.run import resume_capture

    run_dir = Path(args.run_dir)
    try:
        meta = json.loads((run_dir / "run.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        from brdfval.errors import BRDFFormatError

        raise BRDFFormatError(run_dir / "run.json", f"cannot be read ({exc})") from exc
    recorded = []
    for key in ("port", "dialect", "camera_port", "light_port"):
        if getattr(args, key) is None:
            setattr(args, key, meta.get(key))
            if key.endswith("port") and meta.get(key):
                recorded.append(f"--{key.replace('_', '-')} {meta[key]}")
    plan = read_plan(run_dir / "plan.json")
    _check_camera(args)
    with _run_folder(args.run_dir, "brdfval capture resume"):  # before the port is opened
        try:
            inst = _connect(args, plan.rig)
        except InstrumentDisconnected as exc:
            if not recorded or "cannot open" not in str(exc):
                raise
            # a port that went away (a restarted simulator, a USB adapter re-plugged) has a new name
            raise InstrumentDisconnected(
                f"{exc}; the run's {' and '.join(recorded)} come from {run_dir / 'run.json'}: give the "
                "ports the instrument answers on now"
            ) from exc
        try:
            result = resume_capture(run_dir, inst, progress=not args.quiet,
                                    source=_live_source(meta.get("live")))
        finally:
            inst.close()
    _report(result)
    return 0


def _connection_options(p: argparse.ArgumentParser, required: bool) -> None:
    p.add_argument(
        "--port",
        required=required,
        default=None,
        help="motion controller port: device path or pyserial URL (the light answers on it too)",
    )
    p.add_argument(
        "--dialect",
        choices=("zaber", "grbl"),
        default=None if not required else "zaber",
        help="motion controller protocol",
    )
    p.add_argument("--camera-port", default=None, help="camera port (the simulator's camera pty)")
    p.add_argument("--light-port", default=None, help="light source on its own port")
    p.add_argument("--timeout", type=positive_float, default=0.5, help="seconds to wait for one reply")
    p.add_argument(
        "--reset-wait",
        type=nonnegative_float,
        default=2.0,
        help="GRBL: seconds to wait for the welcome message of a board that resets when its port opens "
        "(Arduino); 0 for a controller without auto-reset",
    )
    p.add_argument(
        "--motion-timeout",
        type=positive_float,
        default=30.0,
        help="seconds a move may overrun its modelled duration before the run stops",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "gonio-sim",
        "run the simulated goniometer on a pty pair",
        "brdfval gonio-sim --material m010_fabric03 --faults drop=0.01,lost_steps=0.002",
    )
    p.add_argument("--material", default=None, help="UTIA table file or built-in material name")
    p.add_argument("--dialect", choices=("zaber", "grbl"), default="zaber")
    p.add_argument(
        "--grbl-axes",
        type=int,
        choices=(3, 4),
        default=4,
        help="GRBL axes: 4 (a 4-axis build of the GRBL 1.1 protocol) or 3 (stock GRBL 1.1h, which the "
        "drivers refuse)",
    )
    p.add_argument(
        "--faults",
        type=fault_spec,
        default=None,
        help="KIND=RATE or KIND@COMMAND, comma separated; KIND: timeout, drop, garble, reject, "
        "lost_steps, disconnect",
    )
    p.add_argument("--seed", type=nonnegative_int, default=0, help="noise and fault seed")
    p.add_argument("--drift", type=fraction, default=0.01, help="light output lost per hour (fraction)")
    p.add_argument("--rig", default=None, help="rig file (JSON or TOML)")
    p.add_argument("--json", action="store_true", help="print the ports as one JSON line")
    p.add_argument("--no-stdin", action="store_true", help="do not stop at the end of standard input")
    p.set_defaults(func=_gonio_sim)

    c = add_command(
        subparsers,
        "capture",
        "plan, run and resume goniometer measurements",
        "brdfval capture plan --full --out plan.json",
    )
    sub = c.add_subparsers(dest="capture_command", metavar="STEP", required=True)
    pl = add_command(
        sub,
        "plan",
        "order the axis moves of a capture to minimise its duration",
        "brdfval capture plan --pattern adaptive_1438.json --out plan.json",
    )
    what = pl.add_mutually_exclusive_group(required=True)
    what.add_argument("--pattern", help="sampling pattern JSON")
    what.add_argument("--full", action="store_true", help="all 29,161 reciprocal grid samples")
    what.add_argument("--bonn", action="store_true", help="the 81 x 81 = 6,561 raw directions")
    pl.add_argument("--rig", default=None, help="rig file (JSON or TOML); default: the paper-like rig")
    pl.add_argument("--no-optimise", action="store_true", help="keep the pattern's order")
    pl.add_argument("--out", required=True, help="plan file to write")
    pl.set_defaults(func=_plan)

    r = add_command(
        sub,
        "run",
        "measure a plan on the goniometer into RUN_DIR",
        "brdfval capture run --port /dev/pts/3 --camera-port /dev/pts/4 --plan plan.json --out run1",
    )
    _connection_options(r, required=True)
    r.add_argument("--plan", required=True, help="plan file from `capture plan`")
    r.add_argument("--out", required=True, help="run folder (journal, table.bin, summary.json)")
    r.add_argument("--white-reflectance", type=reflectance, default=0.99,
                   help="reflectance of the white standard")
    from brdfval.sampling.registry import live_methods

    r.add_argument(
        "--live",
        choices=live_methods(),
        default=None,
        help="let this method choose each next sample from the values measured so far "
        "(the plan then only gives rig and brackets)",
    )
    r.add_argument("--count", type=positive_int, default=None, help="samples for --live")
    r.add_argument("--db", default=None,
                   help="database folder of a --live method that learns from one (default: built-in)")
    r.add_argument("--exclude", default=None, help="database material the --live method never uses")
    r.add_argument(
        "--no-sweeps",
        action="store_true",
        help="measure the slices of a plan that sweeps them (slices, proposed1) point by point, even "
        "where the controller can sweep",
    )
    r.add_argument(
        "--no-table",
        action="store_true",
        help="keep the journal and samples.npz only; skip building the full table",
    )
    r.set_defaults(func=_run)

    s = add_command(
        sub,
        "resume",
        "continue an interrupted run without losing or repeating a sample",
        "brdfval capture resume run1 --port /dev/pts/5",
    )
    s.add_argument("run_dir", help="run folder of the interrupted run")
    _connection_options(s, required=False)
    s.set_defaults(func=_resume)
