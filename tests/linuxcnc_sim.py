"""LinuxCNC's simulator of its sample xyzac-trt trunnion, run headless for the tests.

The sample configuration (linuxcnc-uspace's sim/axis/vismach/5axis/table-rotary-tilting) is
copied into a folder of the test's and changed only where a display would be needed: its DISPLAY
is this module run as a small program (the `linuxcnc` Python module: estop reset, machine on,
home, M428 for the 5-axis mode when asked, open the program, run it, sample the joints), its
vismach and PyVCP panels and the manual tool-change dialog are dropped, and the tool table holds
T1 of length 0 (so the joints carry the tool tip). Everything else is LinuxCNC's: the
xyzac-trt-kins kinematics with the sample's y-offset 20 and z-offset 10, limits, the trajectory
planner and the servo loop. `rtapi_app` refuses to run as root, so as root the simulator runs as
nobody (setpriv). Returns the samples: (program line, motion type, joints X Y Z A C) while the
program runs, up to a given line.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

SAMPLE = "/usr/share/doc/linuxcnc/examples/sample-configs/sim/axis/vismach/5axis/table-rotary-tilting"


def prepare(folder: str) -> str:
    """The sample configuration, headless, in `folder`; returns its INI file."""
    config = os.path.join(folder, "config")
    shutil.copytree(SAMPLE, config)
    ini = os.path.join(config, "xyzac-trt.ini")
    lines, section = [], None
    for line in open(ini).read().splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            section = stripped
        key = stripped.split("=")[0].strip()
        if section == "[DISPLAY]" and key in ("DISPLAY", "PYVCP", "OPEN_FILE"):
            continue
        if section == "[HAL]" and key in ("POSTGUI_HALFILE",):
            continue
        if section == "[HAL]" and key == "HALFILE":
            line = "HALFILE = LIB:basic_sim.tcl -no_use_hal_manualtoolchange"
        if section == "[HAL]" and key == "HALCMD":
            if "xyzac-trt-gui" in line and "net" not in line:
                continue                                   # loadusr of the vismach window
            line = re.sub(r"\s+xyzac-trt-gui\.[\w.-]+", "", line)
            if re.match(r"\s*HALCMD\s*=\s*net\s+\S+\s+joint\.\d\.pos-fb\s*$", line):
                continue                                   # a net that only fed the vismach window
        if section == "[EMCIO]" and key == "TOOL_TABLE":
            line = "TOOL_TABLE = sim.tbl"
        lines.append(line)
        if stripped == "[DISPLAY]":
            lines.append(f"DISPLAY = {os.path.join(config, 'display')}")
    with open(ini, "w") as out:
        out.write("\n".join(lines) + "\n")
    # LinuxCNC starts the display as `DISPLAY -ini FILE`: a wrapper that runs this module.
    with open(os.path.join(config, "display"), "w") as out:
        out.write(f"#!/bin/sh\nexec {sys.executable} {os.path.abspath(__file__)} --display \"$@\"\n")
    os.chmod(os.path.join(config, "display"), 0o755)
    with open(os.path.join(config, "sim.tbl"), "w") as out:
        out.write("T1 P1 Z0 D4\n")
    return ini


def run(program: str, kinematics: str, until_line: int, timeout: float = 240.0) -> dict:
    """Run `program` on the simulated trunnion, in its identity kinematics ("identity") or its
    5-axis mode ("xyzac", M428), up to program line `until_line`; the samples and any errors."""
    folder = tempfile.mkdtemp(prefix="dscarver-linuxcnc-")
    try:
        os.chmod(folder, 0o777)
        ini = prepare(folder)
        shutil.copy(program, os.path.join(folder, "program.ngc"))
        out = os.path.join(folder, "samples.json")
        for root, dirs, files in os.walk(folder):
            for name in dirs + files:
                os.chmod(os.path.join(root, name), 0o777)
        env = dict(os.environ, HOME=folder, DSC_SIM_OUT=out, DSC_SIM_PROGRAM=os.path.join(folder, "program.ngc"),
                   DSC_SIM_KINS=kinematics, DSC_SIM_LINE=str(until_line), DISPLAY="")
        command = ["linuxcnc", ini]
        if os.geteuid() == 0:
            command = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] + command
        done = subprocess.run(command, cwd=os.path.dirname(ini), env=env, capture_output=True, text=True,
                              timeout=timeout)
        if not os.path.exists(out):
            raise RuntimeError("the simulator wrote no samples:\n" + done.stdout[-3000:] + done.stderr[-3000:])
        with open(out) as handle:
            return json.load(handle)
    finally:
        subprocess.run(["pkill", "-u", "65534", "-f", "rtapi_app|milltask|linuxcncsvr|halcmd|io"],
                       capture_output=True) if os.geteuid() == 0 else None
        shutil.rmtree(folder, ignore_errors=True)


def display() -> None:
    """The DISPLAY program LinuxCNC starts: drive the machine and sample its joints."""
    import linuxcnc

    out, program = os.environ["DSC_SIM_OUT"], os.environ["DSC_SIM_PROGRAM"]
    until, kinematics = int(os.environ["DSC_SIM_LINE"]), os.environ["DSC_SIM_KINS"]
    stat, command, errors = linuxcnc.stat(), linuxcnc.command(), linuxcnc.error_channel()
    result = {"samples": [], "errors": [], "kinematics": kinematics}

    def poll_errors():
        message = errors.poll()
        while message:
            result["errors"].append(message[1])
            message = errors.poll()

    def wait(condition, seconds=30.0):
        end = time.time() + seconds
        while time.time() < end:
            stat.poll()
            poll_errors()
            if condition():
                return True
            time.sleep(0.02)
        return False

    try:
        command.state(linuxcnc.STATE_ESTOP_RESET)
        command.state(linuxcnc.STATE_ON)
        wait(lambda: stat.task_state == linuxcnc.STATE_ON)
        command.mode(linuxcnc.MODE_MANUAL)
        command.wait_complete()
        command.home(-1)
        wait(lambda: all(stat.homed[:5]))
        command.mode(linuxcnc.MODE_MDI)
        command.wait_complete()
        if kinematics == "xyzac":
            command.mdi("M428")
            command.wait_complete(10)
            wait(lambda: stat.interp_state == linuxcnc.INTERP_IDLE)
        command.mode(linuxcnc.MODE_AUTO)
        command.wait_complete()
        command.program_open(program)
        command.auto(linuxcnc.AUTO_RUN, 0)
        started = time.time()
        while time.time() - started < 200:
            stat.poll()
            poll_errors()
            line = stat.motion_line
            result["samples"].append([line, stat.motion_type] + list(stat.joint_actual_position[:5]))
            if line >= until or (time.time() - started > 2 and stat.interp_state == linuxcnc.INTERP_IDLE):
                break
            time.sleep(0.004)
        command.abort()
    except Exception as exc:       # recorded for the test, which then fails with it
        result["errors"].append(f"display: {type(exc).__name__}: {exc}")
    with open(out, "w") as handle:
        json.dump(result, handle)


if __name__ == "__main__" and "--display" in sys.argv:
    display()
