"""The bring-up's supervisor (hybrid_bringup.bringup.processes) with stand-in processes.

No ROS: small Python programs take the places of the nodes, so that the order of the stop,
the SIGKILL after ``stop_timeout``, a crash noticed and the process groups can be observed.
"""

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from hybrid_bringup.bringup import processes
from hybrid_bringup.bringup.config import parse_config
from hybrid_bringup.bringup.processes import STOP_ORDER, ProcessSpec, Supervisor
from hybrid_bringup.errors import ProcessDiedError, ProcessStartError

#: A stand-in node: notes its SIGINT in a shared file, takes ``linger`` s to stop, exit 0.
#: ``ignore`` makes it ignore SIGINT; ``crash`` makes it exit 3 after that many seconds;
#: ``child`` starts a grandchild (in its process group) that just sleeps.
PROGRAM = r"""
import os, signal, subprocess, sys, time
name, record, linger, ignore, crash, child = sys.argv[1:7]
def on_int(*_):
    with open(record, "a") as f:
        f.write(f"{name} {time.monotonic()}\n")
    if ignore == "1":
        return
    time.sleep(float(linger))
    sys.exit(0)
signal.signal(signal.SIGINT, on_int)
if child == "1":
    keep = "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); time.sleep(60)"
    p = subprocess.Popen([sys.executable, "-c", keep])
    with open(record + ".grandchild", "w") as f:
        f.write(str(p.pid))
print(f"{name} up", flush=True)
start = time.monotonic()
while True:
    time.sleep(0.02)
    if float(crash) and time.monotonic() - start > float(crash):
        print(f"{name}: something broke", flush=True)
        sys.exit(3)
"""


def stand_ins(tmp_path, monkeypatch, behaviour=None):
    """Patch the supervisor to start stand-ins for every process of STOP_ORDER."""
    behaviour = behaviour or {}
    record = tmp_path / "sigint.txt"
    script = tmp_path / "node.py"
    script.write_text(PROGRAM)

    def fake_plan(config, extra_parameters=None, share=None):
        specs = []
        for name in ("recorder", "simulator", "driver", "ik_server", "trajectory_server"):
            b = {"linger": 0.2, "ignore": 0, "crash": 0, "child": 0, **behaviour.get(name, {})}
            args = (str(script), name, str(record), str(b["linger"]), str(b["ignore"]))
            specs.append(
                ProcessSpec("python", "python", name, args + (str(b["crash"]), str(b["child"])))
            )
        return specs

    monkeypatch.setattr(processes, "plan_processes", fake_plan)
    python = Path(sys.executable)
    monkeypatch.setattr(processes, "installed_executable", lambda package, exe: python)
    return record


def supervisor(tmp_path, **config):
    lines = []
    sup = Supervisor(
        parse_config({"log_dir": str(tmp_path / "logs"), **config}, base_dir=tmp_path),
        log=lines.append,
    )
    return sup, lines


def wait_up(sup):
    end = time.monotonic() + 10
    while time.monotonic() < end:
        logs = [c.log_path for c in sup.children.values()]
        if all(log.exists() and "up" in log.read_text() for log in logs):
            return
        time.sleep(0.05)
    raise AssertionError("stand-ins did not start")


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie (not yet reaped by its parent) counts as gone
    stat = Path(f"/proc/{pid}/stat")
    return not stat.exists() or stat.read_text().split()[2] == "Z"


def test_stop_sends_sigint_in_order_and_waits_for_each(tmp_path, monkeypatch):
    record = stand_ins(tmp_path, monkeypatch, {"driver": {"linger": 0.5}})
    sup, lines = supervisor(tmp_path)
    sup.start()
    wait_up(sup)
    sup.check()  # everything runs
    report = sup.stop()
    order = [line.split() for line in record.read_text().splitlines()]
    assert [name for name, _ in order] == list(STOP_ORDER)
    # the driver's SIGINT came after the trajectory_server had exited, and the recorder's
    # after the driver's stop had ended (0.5 s)
    times = {name: float(t) for name, t in order}
    assert times["recorder"] - times["driver"] >= 0.5
    assert report.clean and report.returncodes == {name: 0 for name in STOP_ORDER}
    assert all(not c.alive() for c in sup.children.values())
    assert any(line.startswith("bringup: stopped driver (exit 0") for line in lines)
    assert sup.stop() is report  # idempotent


def test_a_process_ignoring_sigint_is_killed_after_the_stop_timeout(tmp_path, monkeypatch):
    stand_ins(tmp_path, monkeypatch, {"driver": {"ignore": 1}})
    sup, lines = supervisor(tmp_path, stop_timeout=0.5)
    sup.start()
    wait_up(sup)
    started = time.monotonic()
    report = sup.stop()
    assert 0.5 <= time.monotonic() - started < 5.0
    assert report.killed == ["driver"] and report.returncodes["driver"] == -signal.SIGKILL
    assert not report.clean
    assert any("driver did not stop within 0.5 s of SIGINT: killed" in line for line in lines)
    assert all(not c.alive() for c in sup.children.values())


def test_a_crashed_process_is_named_with_its_status_and_output(tmp_path, monkeypatch):
    stand_ins(tmp_path, monkeypatch, {"ik_server": {"crash": 0.3}})
    sup, _ = supervisor(tmp_path)
    sup.start()
    end = time.monotonic() + 10
    with pytest.raises(ProcessDiedError) as info:
        while time.monotonic() < end:
            sup.check()
            time.sleep(0.05)
    message = str(info.value)
    assert message.startswith("ik_server (python) exited 3")
    assert "ik_server: something broke" in message  # the end of its log
    report = sup.stop()
    assert report.returncodes["ik_server"] == 3
    assert all(report.returncodes[n] == 0 for n in STOP_ORDER if n != "ik_server")
    assert all(not c.alive() for c in sup.children.values())


def test_grandchildren_are_killed_with_their_process_group(tmp_path, monkeypatch):
    record = stand_ins(tmp_path, monkeypatch, {"simulator": {"child": 1}})
    sup, _ = supervisor(tmp_path)
    sup.start()
    wait_up(sup)
    end = time.monotonic() + 5
    marker = Path(str(record) + ".grandchild")
    while not marker.exists() and time.monotonic() < end:
        time.sleep(0.05)
    grandchild = int(marker.read_text())
    # each child leads its own process group, apart from this process's (no terminal SIGINT)
    for child in sup.children.values():
        assert os.getpgid(child.pid) == child.pid != os.getpgid(0)
    sup.stop()
    end = time.monotonic() + 5
    while not gone(grandchild) and time.monotonic() < end:
        time.sleep(0.05)
    assert gone(grandchild)


def test_a_missing_executable_is_named(tmp_path):
    with pytest.raises(ProcessStartError, match="package no_such_package is not installed"):
        processes.installed_executable("no_such_package", "x")
