"""``blade-rig``: the command-line front end.

Every user error (bad option, out-of-range parameter, missing file) ends with one line on
stderr naming the problem and exit status 2; nothing prints a traceback for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from blade_rig_sim.errors import BladeRigError, InputError
from blade_rig_sim.files import write_text

EXIT_USAGE = 2
#: The longest stretch a recording may risk losing (as rig.flush_interval_s) [s].
MAX_FLUSH_INTERVAL_S = 60.0
#: K_eq/K_φ beyond this is no freeplay question (and overflows the eigenproblem).
MAX_KEQ_RATIO = 100.0


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="ROS parameters YAML (default: config/rig.yaml)")
    p.add_argument("--case", choices=("A", "B", "C"))
    p.add_argument("--U", dest="airspeed_mps", type=float, metavar="M_PER_S", help="airspeed")
    p.add_argument("--theta0-deg", type=float)
    p.add_argument("--theta-s-deg", type=float)
    p.add_argument("--freq-hz", type=float)
    p.add_argument("--phi0", type=float, metavar="RAD", help="initial φ")
    p.add_argument("--phid0", type=float, metavar="RAD_PER_S", help="initial φ'")
    p.add_argument("--beta0", type=float, metavar="RAD", help="initial β")
    p.add_argument("--betad0", type=float, metavar="RAD_PER_S", help="initial β'")
    p.add_argument("--dt", type=float, metavar="S", help="RK4 step")
    _add_onera_set(p)
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="any model parameter, e.g. --set onera.sigma_m=0 (repeatable)",
    )


def _add_onera_set(p: argparse.ArgumentParser) -> None:
    from blade_rig_sim.model.onera_sets import ONERA_SETS

    p.add_argument("--onera-set", metavar="NAME", help="a named set of ONERA constants ("
                   f"{', '.join(ONERA_SETS)}); replaces the file's onera.*, --set still wins")


_OPTION_KEYS = {
    "case": "case", "airspeed_mps": "airspeed_mps", "theta0_deg": "theta0_deg",
    "theta_s_deg": "theta_s_deg", "freq_hz": "freq_hz", "phi0": "initial.phi_rad",
    "phid0": "initial.phi_dot_radps", "beta0": "initial.beta_rad",
    "betad0": "initial.beta_dot_radps", "dt": "dt_s",
}


def _overrides(args: argparse.Namespace) -> dict[str, object]:
    out: dict[str, object] = {
        key: getattr(args, attr)
        for attr, key in _OPTION_KEYS.items()
        if getattr(args, attr, None) is not None
    }
    out.update(_set_values(args.set))
    return out


def _set_values(items: Sequence[str]) -> dict[str, int | float | str]:
    """``--set KEY=VALUE`` options as a flat mapping (values typed as int, float or str)."""
    out: dict[str, int | float | str] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        out[key.strip()] = _scalar(text.strip())
    return out


def _scalar(text: str) -> int | float | str:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _load(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from blade_rig_sim.model.params import load_config

    return load_config(args.config, _overrides(args), onera=_onera_values(args))


def _onera_values(args: argparse.Namespace) -> dict[str, float] | None:
    """The values of the set ``--onera-set`` names, if any."""
    from blade_rig_sim.model.onera_sets import onera_set

    return None if args.onera_set is None else onera_set(args.onera_set).values()


def cmd_simulate(args: argparse.Namespace) -> int:
    from blade_rig_sim.analysis.amplitude import reference_phi, run_amplitude
    from blade_rig_sim.stepping.simulate import simulate

    config = _load(args)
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
        from blade_rig_sim.analysis.recording import Recording

        rec = Recording.from_trajectory(traj, str(args.out or ""))
        summary["plots"] = [str(p) for p in plot_recording(rec, args.plot)]
    print(json.dumps(summary))
    return 0


def cmd_flutter(args: argparse.Namespace) -> int:
    from blade_rig_sim.model import flutter

    config = _load(args)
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
    from blade_rig_sim.model.params import read_parameter_file
    from blade_rig_sim.resources import default_config_path
    from blade_rig_sim.rig.parameters import NODE_PARAMETERS
    from blade_rig_sim.rig.servo import ServoSpec

    values: dict[str, object] = {k: s.default for k, s in NODE_PARAMETERS.items()}
    values.update({k: v for k, v in read_parameter_file(
        args.config or default_config_path()).items() if k in NODE_PARAMETERS})
    for key, value in _set_values(args.set).items():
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
    from blade_rig_sim.control.linear import linearize

    lm = linearize(_load(_model_overrides(args)), servo=_servo(args), side=args.side)
    summary: dict[str, object] = {
        **lm.operating_point, "states": list(lm.states), "inputs": list(lm.inputs),
        "outputs": list(lm.outputs),
        "eigenvalues": [[round(z.real, 6), round(z.imag, 6)] for z in lm.eigenvalues()]}
    if args.out is not None:
        summary["out"] = str(lm.save(args.out))
    print(json.dumps(summary))
    return 0


def cmd_suppressor_design(args: argparse.Namespace) -> int:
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
    s = design(_load(_model_overrides(args)), delay_steps=args.delay_steps, servo=_servo(args),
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
    from blade_rig_sim.ros.recorder import RecordOptions
    from blade_rig_sim.ros.recorder import main as record_main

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
    from blade_rig_sim.tools.runsheet import execute, load_sheet

    index = execute(load_sheet(args.sheet))
    print(json.dumps({"runs": len(index), "index": str(Path(index[0]["bag"]).parent /
                                                      "index.json")}))
    return 0 if all(e["exit_code"] == 0 for e in index) else 1


def cmd_up(args: argparse.Namespace) -> int:
    from blade_rig_sim.tools.bringup import up

    return up(args.config_file)


def cmd_paper(args: argparse.Namespace) -> int:
    from blade_rig_sim.report.paper import build
    from blade_rig_sim.report.sweeps import SchedulerTLS, connect

    only = None if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    tls_files = (args.tls_ca, args.tls_cert, args.tls_key)
    if any(tls_files) and not all(tls_files):
        raise InputError("--tls-ca, --tls-cert and --tls-key go together")
    tls = SchedulerTLS(ca_file=args.tls_ca, cert_file=args.tls_cert,
                       key_file=args.tls_key) if all(tls_files) else None
    client = connect(args.scheduler, allow_remote=args.allow_remote_scheduler,
                     tls=tls) if args.scheduler else None
    try:
        rep = build(args.out, quick=args.quick, client=client, sensitivity=args.sensitivity,
                    only=only, overrides=_set_values(args.set), onera_set=args.onera_set)
    finally:
        if client is not None:
            client.close()  # type: ignore[no-untyped-call]
    verdicts: dict[str, int] = {}
    for c in rep.claims:
        verdicts[c.verdict] = verdicts.get(c.verdict, 0) + 1
    print(json.dumps({"report": str(args.out / "report.md"), "claims": verdicts}))
    return 0


def cmd_node(args: argparse.Namespace) -> int:
    from blade_rig_sim.ros.node import main as node_main

    return node_main(node_argv(args))


def node_argv(args: argparse.Namespace) -> list[str]:
    """The rig node's command line: the parameters file, the ONERA set's values, ``--live``,
    then the user's ``-p`` items (rcl applies them in this order, so the user's win)."""
    from blade_rig_sim.resources import default_config_path

    config = args.config if args.config is not None else default_config_path()
    if not config.exists():
        raise InputError(f"no such file: {config}")
    ros_args = ["--ros-args", "--params-file", str(config)]
    for key, value in (_onera_values(args) or {}).items():  # after the file, before the -p
        ros_args += ["-p", f"{key}:={value!r}"]                # items that may override it
    if args.live:
        ros_args += ["-p", "rig.live:=true"]
    for item in args.param:
        ros_args += ["-p", item]
    return ["rig_node", *ros_args, *args.ros_args]


def _joints(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from blade_rig_sim.analysis.recording import JointNames

    return JointNames.parse(args.joints) if args.joints else JointNames()


def cmd_analyze(args: argparse.Namespace) -> int:
    from blade_rig_sim.analysis.plots import plot_recording
    from blade_rig_sim.analysis.recording import load_segments
    from blade_rig_sim.analysis.summary import summarize

    if args.transient < 0 or not math.isfinite(args.transient):
        raise InputError(f"--transient must be a finite number ≥ 0, got {args.transient}")
    segments = load_segments(args.bag, _joints(args))
    out = args.out if args.out is not None else _default_analysis_dir(args.bag)
    results = []
    for rec in segments:
        summary = summarize(rec, transient_s=args.transient,
                            lyapunov=not args.no_lyapunov).as_dict()
        where = out if len(segments) == 1 else out / f"segment-{rec.segment[0]}"
        plots = plot_recording(rec, where, transient_s=args.transient)
        summary["plots"] = [str(p) for p in plots]
        results.append(summary)
        print(f"pictures in {where}/: " + ", ".join(p.name for p in plots), file=sys.stderr)
    document = results[0] if len(results) == 1 else {
        "source": str(args.bag), "segments": results, "warnings": results[0]["warnings"]}
    write_text(out / "summary.json", json.dumps(document, indent=2, default=str))
    for line in dict.fromkeys(w for r in results for w in r["warnings"]):
        print(f"blade-rig analyze: warning: {line}", file=sys.stderr)
    briefs = [{k: r[k] for k in ("segment", "mu", "mu_pp", "class", "dominant_hz")}
              for r in results]
    brief = briefs[0] if len(briefs) == 1 else {"segments": briefs}
    print(json.dumps({**brief, "summary": str(out / "summary.json")}))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from blade_rig_sim.analysis.plots import plot_comparison
    from blade_rig_sim.analysis.recording import load_recording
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
    from blade_rig_sim.bags.reader import bag_info
    from blade_rig_sim.tools.baginfo import info_table

    info = bag_info(args.bag)
    print(json.dumps(info.as_dict(), indent=2) if args.json else info_table(info))
    return 0


def cmd_bag_repair(args: argparse.Namespace) -> int:
    from blade_rig_sim.bags.repair import repair

    print(json.dumps(repair(args.bag).as_dict()))
    return 0


def _num(x: float) -> float | None:
    return round(x, 6) if math.isfinite(x) else None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="blade-rig", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser("simulate", help="integrate one run offline (no ROS)")
    _add_run_options(sim)
    sim.add_argument("--duration", type=float, default=20.0, metavar="S")
    sim.add_argument("--method", choices=("rk4", "fine", "event"), default="rk4")
    sim.add_argument("--out", type=Path, help="write the trajectory (.npz)")
    sim.add_argument("--plot", type=Path, metavar="DIR", help="write time-history and phase plots")
    sim.set_defaults(func=cmd_simulate)

    flt = sub.add_parser("flutter", help="linear flutter and divergence speeds (§6)")
    _add_run_options(flt)
    flt.add_argument("--keq-ratio", type=float, default=1.0, help="K_eq/K_φ (default 1)")
    flt.set_defaults(func=cmd_flutter)

    ana = sub.add_parser("analyze", help="plots and summary.json of a bag or simulate output")
    ana.add_argument("bag", type=Path, help="rosbag2 directory, .mcap or simulate .npz")
    ana.add_argument("--out", type=Path, help="output directory (default BAG-analysis)")
    ana.add_argument("--transient", type=float, default=10.0, metavar="S",
                     help="sim time discarded before sections (default 10 s, §7.3)")
    ana.add_argument("--no-lyapunov", action="store_true",
                     help="classify chaos by the distinct-points proxy only")
    ana.add_argument("--joints", metavar="flap=NAME,pitch=NAME",
                     help="the names of the flap and pitch joints in /joint_states "
                          "(default flap, pitch)")
    ana.set_defaults(func=cmd_analyze)

    rec = sub.add_parser("record", help="record topics of the graph (raw CDR) into a bag")
    rec.add_argument("topics", nargs="*", help="topics to record (default: all)")
    rec.add_argument("-o", "--output", type=Path, required=True, help="bag directory to create")
    rec.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                     help="longest stretch of data a crash may lose (default 1 s)")
    rec.add_argument("-e", "--regex", metavar="REGEX", help="also the topics matching this")
    rec.add_argument("-x", "--exclude", metavar="REGEX", help="not the topics matching this")
    rec.add_argument("--use-sim-time", action="store_true",
                     help="log times from /clock instead of the wall clock")
    rec.add_argument("-d", "--max-bag-duration", type=float, default=0.0, metavar="S",
                     help="start a new file after this much log time (default 0: never)")
    rec.add_argument("-b", "--max-bag-size", type=int, default=0, metavar="BYTES",
                     help="start a new file after this many bytes (default 0: never)")
    rec.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                     help="MCAP chunk compression (default zstd)")
    rec.set_defaults(func=cmd_record)

    rpl = sub.add_parser("replay", help="republish a bag with its original timing")
    rpl.add_argument("bag", type=Path)
    rpl.add_argument("--rate", type=float, default=1.0)
    rpl.add_argument("--loop", action="store_true")
    rpl.add_argument("--clock", action="store_true", help="publish /clock from the bag's time")
    rpl.add_argument("--topics", nargs="+", default=[], metavar="TOPIC")
    rpl.add_argument("--remap", action="append", default=[], metavar="FROM:=TO")
    rpl.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                     help="start this far into the bag (seeks; nothing before it is read)")
    rpl.add_argument("--wait-for-subscribers", type=float, default=2.0, metavar="S",
                     help="wait at most this long for every topic to be subscribed (default 2)")
    rpl.set_defaults(func=cmd_replay)

    pap = sub.add_parser("paper", help="the paper's figures and claims: report.md, claims.json")
    pap.add_argument("--out", type=Path, default=Path("paper-report"))
    pap.add_argument("--quick", action="store_true", help="coarse grids (CI-sized)")
    pap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                     help="run the sweeps on this dask.distributed cluster (default: local cores)")
    pap.add_argument("--allow-remote-scheduler", action="store_true",
                     help="accept a scheduler off this machine (dask can run code here: only "
                          "one you trust)")
    pap.add_argument("--tls-ca", metavar="FILE", help="CA of a tls:// dask cluster")
    pap.add_argument("--tls-cert", metavar="FILE", help="this client's certificate")
    pap.add_argument("--tls-key", metavar="FILE", help="this client's private key")
    pap.add_argument("--sensitivity", action="store_true",
                     help="also sweep the ONERA σ_m, α_m, e2 and rank them against C1/C2")
    pap.add_argument("--only", metavar="STEP[,STEP]",
                     help="only these steps (fig2, fig3, …, c1, check_34hz)")
    pap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="a model parameter for every run, e.g. a calibrated onera.sigma_m")
    _add_onera_set(pap)
    pap.set_defaults(func=cmd_paper)

    sheet = sub.add_parser("runsheet", help="run a test matrix, one bag per run, with an index")
    sheet.add_argument("sheet", type=Path)
    sheet.set_defaults(func=cmd_runsheet)

    upp = sub.add_parser("up", help="start the rig, a recorder and controllers together")
    upp.add_argument("config_file", type=Path, metavar="CONFIG.yaml")
    upp.set_defaults(func=cmd_up)

    cmp_ = sub.add_parser("compare", help="φ(t) of several bags in one figure")
    cmp_.add_argument("bags", type=Path, nargs="+")
    cmp_.add_argument("--out", type=Path, required=True, help="PNG to write")
    cmp_.add_argument("--mark", type=float, metavar="S", help="draw a line at this sim time")
    cmp_.add_argument("--joints", metavar="flap=NAME,pitch=NAME",
                      help="the flap and pitch joints' names (default flap, pitch)")
    cmp_.set_defaults(func=cmd_compare)

    lin = sub.add_parser("linearize", help="the linearised rig with its servo: state space")
    _add_run_options(lin)
    lin.add_argument("--side", choices=("auto", "inside", "outside", "equivalent"),
                     default="auto", help="freeplay: the side to linearise (default: where "
                     "the equilibrium is), or the limit cycle's equivalent stiffness")
    lin.add_argument("--out", type=Path, help="write the model (.json or .npz)")
    lin.set_defaults(func=cmd_linearize)

    sup = sub.add_parser("suppressor-design",
                         help="the LQR + Kalman flutter suppressor: gains and delay margins")
    _add_run_options(sup)
    sup.add_argument("--delay-steps", type=int, default=1, metavar="N",
                     help="loop delay in control periods the design assumes (default 1)")
    sup.add_argument("--command-weight", type=float, metavar="R",
                     help="LQR weight on θ_cmd² (default 1; larger: gentler)")
    sup.add_argument("--out", type=Path, help="write the design (.json)")
    sup.set_defaults(func=cmd_suppressor_design)

    bag = sub.add_parser("bag", help="inspect or repair a bag")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, parser_class=_Parser)
    info = bag_sub.add_parser("info", help="files, times, and per topic type, count, rate, QoS")
    info.add_argument("bag", type=Path)
    info.add_argument("--json", action="store_true", help="the same as JSON, for scripts")
    info.set_defaults(func=cmd_bag_info)
    rep = bag_sub.add_parser("repair", help="salvage the complete chunks of a truncated bag")
    rep.add_argument("bag", type=Path)
    rep.set_defaults(func=cmd_bag_repair)

    node = sub.add_parser("node", help="run the ROS 2 rig node (rig_node)")
    node.add_argument("--config", type=Path, help="ROS parameters YAML (default: config/rig.yaml)")
    _add_onera_set(node)
    node.add_argument("--live", action="store_true",
                      help="serve the live view: a browser dashboard and Foxglove WebSocket")
    node.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                      help="override one parameter, e.g. -p rig.real_time_factor:=4.0")
    node.add_argument("ros_args", nargs=argparse.REMAINDER, help="further --ros-args")
    node.set_defaults(func=cmd_node)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except BladeRigError as exc:
        print(f"blade-rig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
