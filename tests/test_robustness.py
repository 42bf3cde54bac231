"""Nothing a user types crashes, hangs or silently misleads cdasys (issue 13).

The regression corpus, tests/corpus/*.yaml, holds one netlist per case of the issue; its
header says what `cdasys check` must answer:

    # expect: words of the message        # exit: 2 (default) or 0
    # line: N            the message is at <this file>:N (# file: lib/x.yaml: in that file)
    # where: --set J1.J  the message is at the option
    # set: NAME=VALUE    an override, as on the command line
    # args: --safe       more arguments
    # warn: words        a warning (with # exit: 0)

Every case is checked in-process (as `cdasys check` runs) within 5 s: exit code 2, one
line, `error: file:line: ...`, no traceback.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from cdasys.cli import main

CORPUS = Path(__file__).parent / "corpus"
CASES = sorted(p for p in CORPUS.glob("*.yaml"))


def header(path: Path) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for line in path.read_text().splitlines():
        m = re.match(r"# (\w+): (.*)$", line)
        if not line.startswith("#"):
            break
        if m:
            out.setdefault(m.group(1), []).append(m.group(2))
    return out


def check(capsys, *argv: str) -> tuple[int, str, str, float]:
    t0 = time.perf_counter()
    code = main(["check", *argv])
    dt = time.perf_counter() - t0
    cap = capsys.readouterr()
    return code, cap.out, cap.err, dt


@pytest.mark.parametrize("case", CASES, ids=[p.stem for p in CASES])
def test_corpus_case(case, capsys):
    h = header(case)
    argv = [str(case)] + [a for s in h.get("set", []) for a in ("--set", s)]
    argv += [a for s in h.get("args", []) for a in s.split()]
    code, out, err, dt = check(capsys, *argv)
    assert dt < 5.0, f"{case.name}: {dt:.1f} s"
    assert "Traceback" not in err
    want = int(h.get("exit", ["2"])[0])
    assert code == want, err
    if want == 2:
        assert len(err.strip().splitlines()) == 1, err
        assert err.startswith("error: "), err
        if "where" in h:
            place = h["where"][0]
        else:
            f = CORPUS / h["file"][0] if "file" in h else case
            place = f"{f}:{h['line'][0]}"
        assert err.startswith(f"error: {place}: "), err
    for words in h.get("expect", []):
        assert words in err, err
    for words in h.get("warn", []):
        line = next((x for x in err.splitlines() if words in x), "")
        assert line.startswith(f"warning: {case}:{h['line'][0]}: "), err


def _base(tmp_path: Path, value: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text("components:\n  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}\n"
                 f"  J1: {{type: Inertia, params: {{J: '{value}'}}}}\n"
                 "connections:\n  - [src.flange, J1.flange_a]\n")
    return p


@pytest.mark.parametrize("value, words", [
    ("1 " + "m" * 1_000_000, "is too long"),                  # 1 MB unit string: was 10 s
    ("1 " + "kg*" * 400 + "m^2", "unit of 1203 characters is too long (at most 200)"),
    ("1 " + "(" * 30 + "kg" + ")" * 30, "nest deeper than 20 levels"),
])
def test_long_text_is_refused_quickly(tmp_path, capsys, value, words):
    code, _, err, dt = check(capsys, str(_base(tmp_path, value)))
    assert code == 2 and dt < 2.0, (dt, err)
    assert len(err) < 400, len(err)       # the message does not quote a megabyte
    assert words in err and f"{tmp_path / 'bad.yaml'}:3: " in err, err


def test_no_message_without_a_line(tmp_path, capsys):
    """Messages used to say `file:0` or no place at all."""
    (tmp_path / "base.yaml").write_text(
        "components:\n  J1: {type: Inertia, params: {J: 1 kg*m^2}}\n"
        "  src: {type: ConstantTorque, params: {tau_constant: 1 N*m}}\n"
        "connections:\n  - [src.flange, J1.flange_a]\n")
    f = tmp_path / "over.yaml"
    f.write_text("extends: base.yaml\nexperiment: {stop_time: -1 s}\n")
    code, _, err, _ = check(capsys, str(f))
    assert code == 2 and f"{f}:2: " in err and ":0:" not in err, err


def test_internal_error_is_a_bug_report_not_a_user_error(monkeypatch, capsys, models):
    """An exception no check turned into a message is reported as a bug of cdasys, with
    its place in cdasys, and a distinct exit code."""
    from cdasys.failures import INTERNAL
    from cdasys.solver import diagnose

    def broken(comp):
        raise KeyError("oops")

    monkeypatch.setattr(diagnose, "check_compiled", broken)
    monkeypatch.setattr("cdasys.systems.model.check_compiled", broken)
    code, _, err, _ = check(capsys, str(models / "examples/two_inertias.yaml"))
    assert code == INTERNAL != 2
    assert err.startswith("error: internal error in cdasys at ") and "bug" in err, err
    assert "test_robustness.py" not in err and "KeyError: 'oops'" in err
    assert len(err.strip().splitlines()) == 1


def test_check_says_which_library_files_run(capsys):
    case = CORPUS / "user_library_systemexit.yaml"
    code, out, _, _ = check(capsys, str(CORPUS / "two_torque_sources.yaml"))
    assert "library code     none" in out or code == 2
    ok = CORPUS / "lib" / "ok_library.yaml"
    code, out, err, _ = check(capsys, str(ok))
    assert code == 0, err
    assert "harmless.py (Python code run: trust its source)" in out
    del case


@pytest.mark.parametrize("cmd", ["check", "graph", "run"])
def test_safe_mode_refuses_every_library_command(cli, cmd, tmp_path):
    p = cli(cmd, str(CORPUS / "lib" / "ok_library.yaml"), "--safe",
            *(["--out", str(tmp_path / "o")] if cmd != "check" else []))
    assert p.returncode == 2, p.stderr
    assert "not imported: --safe runs no Python code" in p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_through_the_command(cli):
    """The installed command: exit codes and one line, end to end."""
    for name, code in [("alias_bomb", 2), ("user_library_systemexit", 2),
                       ("start_unused", 0)]:
        t0 = time.perf_counter()
        p = cli("check", str(CORPUS / f"{name}.yaml"))
        assert time.perf_counter() - t0 < 5.0
        assert p.returncode == code, p.stderr
        assert "Traceback" not in p.stderr


# ----------------------------------------------------------------------- bounds


BUCKET = '''
from cdasys.components.base import Component, Parameter, Variable, der, eq

class Bucket(Component):
    """A bucket drained at a constant rate."""
    rate = Parameter("m/s", 1.0)
    h = Variable("m", 1.0, "level", min=0.0, max=2.0)

    def equations(self):
        return [eq(der(self.h), -self.rate)]
'''


@pytest.fixture(scope="module")
def bucket_lib(tmp_path_factory):
    p = tmp_path_factory.mktemp("bucket") / "bucket_lib.py"
    p.write_text(BUCKET)
    return p


@pytest.mark.parametrize("rate, words", [("1 m/s", "b.h = -0.01 m is below its minimum 0 m"),
                                         ("-1 m/s", "b.h = 2.01 m is above its maximum 2 m")])
def test_variable_bounds_end_the_run(bucket_lib, tmp_path, rate, words):
    import cdasys
    from cdasys.solver import SimulationError
    f = tmp_path / "bucket.yaml"
    f.write_text(f"library: [{bucket_lib}]\ncomponents:\n"
                f"  b: {{type: Bucket, params: {{rate: {rate}}}}}\n"
                 "experiment: {stop_time: 3 s, output_interval: 0.01 s}\n")
    with pytest.raises(SimulationError) as e:
        cdasys.load(f).simulate(progress=False)
    msg = str(e.value)
    assert msg.startswith("simulation failed at t = 1.01 s: ") and words in msg, msg
    assert "component b (Bucket)" in msg


def test_bounds_hold_in_a_run_that_stays_inside(models):
    """The blowdown's tank (Volume: p, T, m >= 0) runs to the end."""
    import cdasys
    r = cdasys.load(models / "examples/orifice_discharge.yaml").simulate(progress=False)
    assert r["tank.p"].min() > 0 and r.time[-1] == pytest.approx(12.0)
