"""``blade-rig``: the command-line front end.

Every user error (bad option, out-of-range parameter, missing file) ends with one line on
stderr naming the problem and exit status 2; nothing prints a traceback for bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.report.axes import AXES, FINE_STEP
from blade_rig_sim.tools import verbs
from blade_rig_sim.tools.options import add_onera_set, add_run_options, add_sweep_options
from blade_rig_sim.tools.supervisor import Interrupted
from blade_rig_sim.tools.verbs import EXIT_USAGE

__all__ = ["EXIT_BROKEN_PIPE", "build_parser", "main"]


#: The shell's status for a process its pipe's reader left (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")



def build_parser() -> argparse.ArgumentParser:
    """The ``blade-rig`` argument parser, one sub-command per verb."""
    parser = _Parser(prog="blade-rig", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser("simulate", help="integrate one run offline (no ROS)")
    add_run_options(sim)
    sim.add_argument("--duration", type=float, default=20.0, metavar="S")
    sim.add_argument("--method", choices=("rk4", "fine", "event"), default="rk4")
    sim.add_argument("--out", type=Path, help="write the trajectory (.npz)")
    sim.add_argument("--plot", type=Path, metavar="DIR", help="write time-history and phase plots")
    sim.set_defaults(func=verbs.cmd_simulate)

    flt = sub.add_parser("flutter", help="linear flutter and divergence speeds (§6)")
    add_run_options(flt)
    flt.add_argument("--keq-ratio", type=float, default=1.0, help="K_eq/K_φ (default 1)")
    flt.set_defaults(func=verbs.cmd_flutter)

    ana = sub.add_parser("analyze", help="plots and summary.json of a bag or simulate output")
    ana.add_argument("bag", type=Path, help="rosbag2 directory, .mcap or simulate .npz")
    ana.add_argument("--out", type=Path, help="output directory (default BAG-analysis)")
    ana.add_argument("--switch-on", type=float, metavar="S",
                     help="when a controller switched on [s]: marked, and μ_pp before and "
                          "after it given (default: the first external pitch command)")
    ana.add_argument("--transient", type=float, default=10.0, metavar="S",
                     help="sim time discarded before sections (default 10 s, §7.3)")
    ana.add_argument("--no-lyapunov", action="store_true",
                     help="classify chaos by the distinct-points proxy only")
    ana.add_argument("--joints", metavar="flap=NAME,pitch=NAME",
                     help="the names of the flap and pitch joints in /joint_states "
                          "(default flap, pitch)")
    ana.set_defaults(func=verbs.cmd_analyze)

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
    rec.set_defaults(func=verbs.cmd_record)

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
    rpl.set_defaults(func=verbs.cmd_replay)

    pap = sub.add_parser("paper", help="the paper's figures and claims: report.md, claims.json")
    pap.add_argument("--out", type=Path, default=Path("paper-report"))
    pap.add_argument("--quick", action="store_true", help="coarse grids (CI-sized)")
    add_sweep_options(pap)
    pap.add_argument("--sensitivity", action="store_true",
                     help="also sweep the ONERA σ_m, α_m, e2 and rank them against C1/C2")
    pap.add_argument("--only", metavar="STEP[,STEP]",
                     help="only these steps (fig2, fig3, …, c1, check_34hz)")
    pap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="a model parameter for every run, e.g. a calibrated onera.sigma_m")
    add_onera_set(pap)
    pap.set_defaults(func=verbs.cmd_paper)

    bif = sub.add_parser("bifurcation", help="section points, λ1 and the class against one "
                         "parameter: bifurcation.npz, .json, .png")
    add_run_options(bif)
    bif.add_argument("--parameter", required=True, choices=sorted(AXES),
                     help="what to sweep: U [m/s], theta0, theta_s [deg], freq [Hz], or an "
                          "initial condition phi0, beta0 [rad], phid0, betad0 [rad/s]")
    bif.add_argument("--from", dest="lo", type=float, required=True, metavar="VALUE")
    bif.add_argument("--to", dest="hi", type=float, required=True, metavar="VALUE")
    bif.add_argument("--n", type=int, metavar="N",
                     help=f"values (default: at most {FINE_STEP:g} apart, so that a window "
                          f"{2 * FINE_STEP:g} wide holds two)")
    bif.add_argument("--duration", type=float, default=110.0, metavar="S", help="each run")
    bif.add_argument("--transient", type=float, default=10.0, metavar="S")
    bif.add_argument("--continuation", action="store_true",
                     help="start each run where its neighbour's ended, up and down the range")
    bif.add_argument("--points", type=int, default=200, help="section points kept per value")
    bif.add_argument("--mark", type=float, metavar="VALUE", help="mark this value (a setting)")
    bif.add_argument("--out", type=Path, required=True, metavar="DIR")
    add_sweep_options(bif)
    bif.set_defaults(func=verbs.cmd_bifurcation)

    sheet = sub.add_parser("runsheet", help="run a test matrix, one bag per run, with an index")
    sheet.add_argument("sheet", type=Path)
    sheet.set_defaults(func=verbs.cmd_runsheet)

    upp = sub.add_parser("up", help="start the rig, a recorder and controllers together")
    upp.add_argument("config_file", type=Path, metavar="CONFIG.yaml")
    upp.set_defaults(func=verbs.cmd_up)

    cmp_ = sub.add_parser("compare", help="φ(t) of several bags in one figure")
    cmp_.add_argument("bags", type=Path, nargs="+")
    cmp_.add_argument("--out", type=Path, required=True, help="PNG to write")
    cmp_.add_argument("--mark", type=float, metavar="S", help="draw a line at this sim time")
    cmp_.add_argument("--joints", metavar="flap=NAME,pitch=NAME",
                      help="the flap and pitch joints' names (default flap, pitch)")
    cmp_.set_defaults(func=verbs.cmd_compare)

    lin = sub.add_parser("linearize", help="the linearised rig with its servo: state space")
    add_run_options(lin)
    lin.add_argument("--side", choices=("auto", "inside", "outside", "equivalent"),
                     default="auto", help="freeplay: the side to linearise (default: where "
                     "the equilibrium is), or the limit cycle's equivalent stiffness")
    lin.add_argument("--out", type=Path, help="write the model (.json or .npz)")
    lin.set_defaults(func=verbs.cmd_linearize)

    sup = sub.add_parser("suppressor-design",
                         help="the LQR + Kalman flutter suppressor: gains and delay margins")
    add_run_options(sup)
    sup.add_argument("--delay-steps", type=int, default=1, metavar="N",
                     help="loop delay in control periods the design assumes (default 1)")
    sup.add_argument("--command-weight", type=float, metavar="R",
                     help="LQR weight on θ_cmd² (default 1; larger: gentler)")
    sup.add_argument("--out", type=Path, help="write the design (.json)")
    sup.set_defaults(func=verbs.cmd_suppressor_design)

    bag = sub.add_parser("bag", help="inspect or repair a bag")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, parser_class=_Parser)
    info = bag_sub.add_parser("info", help="files, times, and per topic type, count, rate, QoS")
    info.add_argument("bag", type=Path)
    info.add_argument("--json", action="store_true", help="the same as JSON, for scripts")
    info.set_defaults(func=verbs.cmd_bag_info)
    rep = bag_sub.add_parser("repair", help="salvage the complete chunks of a truncated bag")
    rep.add_argument("bag", type=Path)
    rep.set_defaults(func=verbs.cmd_bag_repair)

    fmu = sub.add_parser("fmu", help="the blade as an FMU (FMI 2.0 / 3.0 co-simulation)")
    fmu_sub = fmu.add_subparsers(dest="fmu_command", required=True, parser_class=_Parser)
    exp = fmu_sub.add_parser("export", help="write a co-simulation FMU of the configured blade")
    add_run_options(exp)
    exp.add_argument("-o", "--output", type=Path, required=True, help="the .fmu file to write")
    exp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version")
    exp.add_argument("--servo", action="append", default=[], metavar="KEY=VALUE",
                     help="a servo parameter (rig.servo.* without the prefix); repeatable")
    exp.set_defaults(func=verbs.cmd_fmu_export)
    ctl = fmu_sub.add_parser("controller", help="a controller FMU answering the rig's states "
                             "(the fmu_controller node)")
    ctl.add_argument("fmu", type=Path, help="the controller FMU (FMI 2.0 or 3.0 co-simulation)")
    ctl.add_argument("--mapping", type=Path, help="rig signals to FMU variables (YAML or JSON)")
    ctl.add_argument("--start-time", type=float, default=0.0, metavar="S",
                     help="sim time from which the FMU's command is sent (the law before)")
    ctl.add_argument("--step-deadline", type=float, default=0.5, metavar="S",
                     help="the longest one doStep may take [s of wall time]")
    ctl.add_argument("ros_args", nargs=argparse.REMAINDER, help="further --ros-args")
    ctl.set_defaults(func=verbs.cmd_fmu_controller)

    node = sub.add_parser("node", help="run the ROS 2 rig node (rig_node)")
    node.add_argument("--config", type=Path, help="ROS parameters YAML (default: config/rig.yaml)")
    add_onera_set(node)
    node.add_argument("--live", action="store_true",
                      help="serve the live view: a browser dashboard and Foxglove WebSocket")
    node.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                      help="override one parameter, e.g. -p rig.real_time_factor:=4.0")
    node.add_argument("ros_args", nargs=argparse.REMAINDER, help="further --ros-args")
    node.set_defaults(func=verbs.cmd_node)
    return parser



def main(argv: Sequence[str] | None = None) -> int:
    """Run ``blade-rig`` with ``argv``; a user error is one line and exit status 2.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: the command line's).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except BladeRigError as exc:
        print(f"blade-rig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # 128 + the signal's number, as a shell reports it
        return exc.exit_status if isinstance(exc, Interrupted) else 130
    except BrokenPipeError:  # the reader went away (``| head``): the rest is not wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nor flushed at exit
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
