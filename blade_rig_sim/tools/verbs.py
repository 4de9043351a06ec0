"""The ``blade-rig`` verbs, one function each.

``cmd_NAME(args)`` does the work of ``blade-rig NAME`` and returns its exit status
(:mod:`blade_rig_sim.tools.cli` parses the command line).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import atomic_output, output_dir, write_text
from blade_rig_sim.tools.options import (
    load,
    onera_values,
    scheduler,
    set_values,
)

__all__ = ["EXIT_USAGE", "MAX_FLUSH_INTERVAL_S", "MAX_KEQ_RATIO", "cmd_analyze", "cmd_bag_info",
           "cmd_bag_repair", "cmd_bifurcation", "cmd_compare", "cmd_flutter", "cmd_fmu_controller",
           "cmd_fmu_export", "cmd_linearize", "cmd_node", "cmd_paper", "cmd_record", "cmd_replay",
           "cmd_runsheet", "cmd_simulate", "cmd_suppressor_design", "cmd_up", "node_argv"]


EXIT_USAGE = 2
#: The longest stretch a recording may risk losing (as rig.flush_interval_s) [s].
MAX_FLUSH_INTERVAL_S = 60.0
#: K_eq/K_φ beyond this is no freeplay question (and overflows the eigenproblem).
MAX_KEQ_RATIO = 100.0



def cmd_simulate(args: argparse.Namespace) -> int:
    """``blade-rig simulate``: one run offline; its summary as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.analysis.amplitude import reference_phi, run_amplitude
    from blade_rig_sim.stepping.simulate import simulate

    config = load(args)
    traj = simulate(config, args.duration, method=args.method)
    diverged = traj.diverged_at is not None
    mu, mu_pp = ((math.inf, math.inf) if diverged
                 else run_amplitude(traj.phi, reference_phi(config)))
    summary: dict[str, object] = {
        "case": config.model.case, "airspeed_mps": config.operating.airspeed_mps,
        "duration_s": float(traj.t[-1]), "mu": _num(mu), "mu_pp": _num(mu_pp),
        "diverged": diverged, "t_diverged": traj.diverged_at,
    }
    if args.out is not None:
        summary["out"] = str(traj.save_npz(args.out))
    if args.plot is not None:
        from blade_rig_sim.analysis.plots import plot_recording
        from blade_rig_sim.analysis.signals import Recording

        rec = Recording.from_trajectory(traj, str(args.out or ""))
        summary["plots"] = [str(p) for p in plot_recording(rec, args.plot)]
    print(json.dumps(summary))
    return 0


def cmd_flutter(args: argparse.Namespace) -> int:
    """``blade-rig flutter``: the flutter boundary, and the LCO amplitude at ``--U``, as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.model import flutter

    config = load(args)
    model = config.model
    if not 0.0 <= args.keq_ratio <= MAX_KEQ_RATIO:
        raise InputError(f"--keq-ratio must be within [0, {MAX_KEQ_RATIO:g}], got "
                         f"{args.keq_ratio}")
    k_eq = args.keq_ratio * model.structure.K_phi
    result: dict[str, object] = {
        "case": model.case,
        "keq_ratio": args.keq_ratio,
        "flutter_speed_mps": _num(flutter.flutter_speed(model, k_eq)),
        "flutter_speed_appendix_literal_mps": _num(
            flutter.flutter_speed(model, k_eq, appendix_literal=True)
        ),
        "eq20_flutter_speed_mps": _num(flutter.eq20_flutter_speed(model, k_eq)),
        "divergence_speed_mps": _num(flutter.divergence_speed(model, k_eq)),
    }
    if args.airspeed_mps is not None:
        result["U"] = args.airspeed_mps
        result["mu"] = _num(flutter.lco_amplitude(model, args.airspeed_mps))
    print(json.dumps(result))
    return 0


def _servo(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """The rig's servo from its parameters file (``--config``) and ``--set rig.servo.*``."""
    from blade_rig_sim.model.parameter_files import read_parameter_file
    from blade_rig_sim.resources import default_config_path
    from blade_rig_sim.rig.parameters import NODE_PARAMETERS
    from blade_rig_sim.rig.servo import ServoSpec

    values: dict[str, object] = {k: s.default for k, s in NODE_PARAMETERS.items()}
    values.update({k: v for k, v in read_parameter_file(
        args.config or default_config_path()).items() if k in NODE_PARAMETERS})
    for key, value in set_values(args.set).items():
        if key.startswith("rig.servo."):
            spec = NODE_PARAMETERS.get(key)
            if spec is None:
                raise InputError(f"unknown servo parameter {key!r}")
            values[key] = spec.validate(value)
    return ServoSpec.from_values(values)


def _model_overrides(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` without the ``--set rig.*`` items (they are the rig's, not the model's)."""
    return argparse.Namespace(**{**vars(args), "set": [
        s for s in args.set if not s.partition("=")[0].strip().startswith("rig.")]})


def cmd_linearize(args: argparse.Namespace) -> int:
    """``blade-rig linearize``: the state-space model at an operating point.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.control.linear import linearize

    lm = linearize(load(_model_overrides(args)), servo=_servo(args), side=args.side)
    summary: dict[str, object] = {
        **lm.operating_point, "states": list(lm.states), "inputs": list(lm.inputs),
        "outputs": list(lm.outputs),
        "eigenvalues": [[round(z.real, 6), round(z.imag, 6)] for z in lm.eigenvalues()]}
    if args.out is not None:
        summary["out"] = str(lm.save(args.out))
    print(json.dumps(summary))
    return 0


def cmd_suppressor_design(args: argparse.Namespace) -> int:
    """``blade-rig suppressor-design``: an LQR + Kalman design, with its margins.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.control.design import (
        Weights,
        delay_margin,
        design,
        spectral_radius,
        write_design,
    )

    if not 0 <= args.delay_steps <= 40:
        raise InputError(f"--delay-steps must be within 0–40, got {args.delay_steps}")
    weights = Weights() if args.command_weight is None else Weights(command=args.command_weight)
    s = design(load(_model_overrides(args)), delay_steps=args.delay_steps, servo=_servo(args),
               weights=weights)
    summary: dict[str, object] = {
        **s.operating_point, "delay_steps": s.delay_steps, "K": s.K[0].round(8).tolist(),
        "delay_margin_steps": delay_margin(s),
        "spectral_radius_by_actual_delay": {str(a): round(spectral_radius(s, a), 5)
                                            for a in range(0, 2 * s.delay_steps + 9)}}
    if args.out is not None:
        summary["out"] = str(write_design(s, args.out))
    print(json.dumps(summary))
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    """``blade-rig record``: record topics into a bag.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.ros.graph_recorder import RecordOptions
    from blade_rig_sim.ros.graph_recorder import main as record_main

    if not 0 < args.flush_interval <= MAX_FLUSH_INTERVAL_S:
        raise InputError(f"--flush-interval must be within (0, {MAX_FLUSH_INTERVAL_S:g}] s, "
                         f"got {args.flush_interval}")
    if not (math.isfinite(args.max_bag_duration) and args.max_bag_duration >= 0):
        raise InputError(f"--max-bag-duration must be ≥ 0 s (0: no split), got "
                         f"{args.max_bag_duration}")
    if args.max_bag_size < 0:
        raise InputError(f"--max-bag-size must be ≥ 0 bytes (0: no split), got "
                         f"{args.max_bag_size}")
    return record_main(args.output, RecordOptions(
        topics=tuple(args.topics), regex=args.regex or "", exclude=args.exclude or "",
        use_sim_time=args.use_sim_time, max_bag_duration_s=args.max_bag_duration,
        max_bag_size=args.max_bag_size, compression=args.compression,
        flush_interval_s=args.flush_interval))


def cmd_replay(args: argparse.Namespace) -> int:
    """``blade-rig replay``: publish a bag's messages on their schedule.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.ros.replay import ReplayOptions, parse_remaps
    from blade_rig_sim.ros.replay import main as replay_main

    opts = ReplayOptions(
        rate=args.rate, loop=args.loop, clock=args.clock, topics=tuple(args.topics),
        remap=parse_remaps(args.remap), start_offset_s=args.start_offset,
        wait_for_subscribers_s=args.wait_for_subscribers,
    )
    if not (math.isfinite(opts.wait_for_subscribers_s) and opts.wait_for_subscribers_s >= 0):
        raise InputError(f"--wait-for-subscribers must be ≥ 0 s, got {args.wait_for_subscribers}")
    if not (math.isfinite(opts.rate) and opts.rate > 0):
        raise InputError(f"--rate must be a positive number, got {args.rate}")
    if not (math.isfinite(opts.start_offset_s) and opts.start_offset_s >= 0):
        raise InputError(f"--start-offset must be ≥ 0, got {args.start_offset}")
    return replay_main(args.bag, opts)


def cmd_runsheet(args: argparse.Namespace) -> int:
    """``blade-rig runsheet``: run a test matrix, one bag per run.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.tools.runsheet import execute, load_sheet

    index = execute(load_sheet(args.sheet))
    print(json.dumps({"runs": len(index), "index": str(Path(index[0]["bag"]).parent /
                                                      "index.json")}))
    return 1 if any("error" in e for e in index) else 0  # a diverged run is a result too


def cmd_up(args: argparse.Namespace) -> int:
    """``blade-rig up``: the rig, a recorder and controllers from one file.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.tools.bringup import up

    return up(args.config_file)


def cmd_paper(args: argparse.Namespace) -> int:
    """``blade-rig paper``: the paper's figures and claims, as a report.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.report.paper import build

    only = None if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    with scheduler(args) as client:
        rep = build(args.out, quick=args.quick, client=client, sensitivity=args.sensitivity,
                    only=only, overrides=set_values(args.set), onera_set=args.onera_set,
                    arithmetic=args.arithmetic, progress=sys.stderr.isatty())
    verdicts: dict[str, int] = {}
    for c in rep.claims:
        verdicts[c.verdict] = verdicts.get(c.verdict, 0) + 1
    print(json.dumps({"report": str(args.out / "report.md"), "claims": verdicts}))
    return 0


def cmd_bifurcation(args: argparse.Namespace) -> int:
    """``blade-rig bifurcation``: a bifurcation diagram along one parameter.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.report.axes import check_span, diagram_values
    from blade_rig_sim.report.bifurcation import bifurcation
    from blade_rig_sim.report.figures import bifurcation_diagram

    values = diagram_values(args.lo, args.hi, args.n)  # every check before any work
    check_span(args.duration, args.transient)
    output_dir(args.out)
    with scheduler(args) as client:
        b = bifurcation(load(args), args.parameter, values, duration_s=args.duration,
                        transient_s=args.transient,
                        continuation=args.continuation, points=args.points, client=client,
                        progress=sys.stderr.isatty(), arithmetic=args.arithmetic)
    paths = b.save(args.out)
    png = args.out / "bifurcation.png"
    with atomic_output(png) as tmp:
        bifurcation_diagram(**b.figure_arguments(args.mark)).savefig(tmp, dpi=110)
    print(json.dumps({"parameter": args.parameter, "values": int(b.values.size),
                      "resolution": round(b.resolution, 6), "files": [str(p) for p in
                                                                     (*paths, png)],
                      "windows": {d.direction: [[w.motion, w.lo, w.hi] for w in d.windows()]
                                  for d in b.diagrams}}))
    return 0


def cmd_node(args: argparse.Namespace) -> int:
    """``blade-rig node``: the rig node itself.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.ros.node import main as node_main

    return node_main(node_argv(args))


def node_argv(args: argparse.Namespace) -> list[str]:
    """The rig node's command line.

    The parameters file, the ONERA set's values, ``--live``, then the user's ``-p`` items (rcl
    applies them in this order, so the user's win).

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.resources import default_config_path

    config = args.config if args.config is not None else default_config_path()
    if not config.exists():
        raise InputError(f"no such file: {config}")
    ros_args = ["--ros-args", "--params-file", str(config)]
    for key, value in (onera_values(args) or {}).items():  # after the file, before the -p
        ros_args += ["-p", f"{key}:={value!r}"]                # items that may override it
    if args.live:
        ros_args += ["-p", "rig.live:=true"]
    for item in args.param:
        ros_args += ["-p", item]
    return ["rig_node", *ros_args, *args.ros_args]


def _joints(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from blade_rig_sim.analysis.signals import JointNames

    return JointNames.parse(args.joints) if args.joints else JointNames()


def cmd_analyze(args: argparse.Namespace) -> int:
    """``blade-rig analyze``: a bag's summary and figures.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.analysis.plots import figure_note, plot_recording
    from blade_rig_sim.analysis.signals import load_segments
    from blade_rig_sim.analysis.summary import summarize

    if args.transient < 0 or not math.isfinite(args.transient):
        raise InputError(f"--transient must be a finite number ≥ 0, got {args.transient}")
    segments = load_segments(args.bag, _joints(args))
    out = args.out if args.out is not None else _default_analysis_dir(args.bag)
    results = []
    for rec in segments:
        summary = summarize(rec, transient_s=args.transient, lyapunov=not args.no_lyapunov,
                            switch_on_s=args.switch_on).as_dict()
        where = out if len(segments) == 1 else out / f"segment-{rec.segment[0]}"
        plots = plot_recording(rec, where, transient_s=args.transient,
                               switch_on_s=args.switch_on)
        summary["plots"] = [str(p) for p in plots]
        notes = {p.name: note for p in plots if (note := figure_note(p))}
        summary["warnings"] += [f"{name}: {note}" for name, note in notes.items()]
        results.append(summary)
        print(f"pictures in {where}/: " + ", ".join(p.name for p in plots), file=sys.stderr)
    document = results[0] if len(results) == 1 else {
        "source": str(args.bag), "segments": results, "warnings": results[0]["warnings"]}
    write_text(out / "summary.json", json.dumps(document, indent=2, default=str))
    for line in dict.fromkeys(w for r in results for w in r["warnings"]):
        print(f"blade-rig analyze: warning: {line}", file=sys.stderr)
    briefs = [{k: r[k] for k in ("segment", "mu", "mu_pp", "class", "dominant_hz")} | (
        {k: r[k] for k in ("switch_on_s", "mu_pp_before", "mu_pp_after")}
        if r["switch_on_s"] is not None else {}) for r in results]
    brief = briefs[0] if len(briefs) == 1 else {"segments": briefs}
    print(json.dumps({**brief, "summary": str(out / "summary.json")}))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``blade-rig compare``: two recordings side by side.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.analysis.plots import plot_comparison
    from blade_rig_sim.analysis.signals import load_recording
    from blade_rig_sim.analysis.summary import summarize

    joints = _joints(args)
    recs = {str(b): load_recording(b, joints) for b in args.bags}
    path = plot_comparison(recs, args.out, args.mark)
    rows = {}
    for label, r in recs.items():
        s = summarize(r, lyapunov=False)
        rows[label] = {"mu": s.mu, "mu_pp": s.mu_pp}
    print(json.dumps({"plot": str(path), "runs": rows}))
    return 0


def _default_analysis_dir(bag: Path) -> Path:
    base = bag.parent / bag.stem if bag.suffix in (".npz", ".mcap") else bag
    return Path(f"{base}-analysis")


def cmd_bag_info(args: argparse.Namespace) -> int:
    """``blade-rig bag info``: what a bag holds, as a table or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.bags.reader import bag_info
    from blade_rig_sim.tools.baginfo import info_table

    info = bag_info(args.bag)
    print(json.dumps(info.as_dict(), indent=2) if args.json else info_table(info))
    return 0


def cmd_bag_repair(args: argparse.Namespace) -> int:
    """``blade-rig bag repair``: make a bag's files whole again.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.bags.repair import repair

    print(json.dumps(repair(args.bag).as_dict()))
    return 0


def cmd_fmu_export(args: argparse.Namespace) -> int:
    """``blade-rig fmu export``: the configured blade as a co-simulation FMU.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.fmi.export import export_fmu

    values = {**load(args).values,
              **{f"rig.servo.{k}": v for k, v in set_values(args.servo).items()}}
    out = export_fmu(values, args.output, fmi_version=args.fmi)
    print(json.dumps({"fmu": str(out), "fmi_version": args.fmi, "bytes": out.stat().st_size}))
    return 0


def cmd_fmu_controller(args: argparse.Namespace) -> int:
    """``blade-rig fmu controller``: a controller FMU as a node of its own.

    Parameters
    ----------
    args : argparse.Namespace
        The verb's parsed options.
    """
    from blade_rig_sim.ros.fmu_controller import main as fmu_main
    from blade_rig_sim.tools.processes import ros_args

    params = {"fmu": str(args.fmu.resolve()), "start_time_s": args.start_time,
              "step_deadline_s": args.step_deadline}
    if args.mapping is not None:
        params["mapping"] = str(args.mapping.resolve())
    extra = [a for a in args.ros_args if a != "--ros-args"]
    return fmu_main(["fmu_controller", *ros_args(None, params), *extra])


def _num(x: float) -> float | None:
    return round(x, 6) if math.isfinite(x) else None

