"""The command line: commands, files they write, exit codes and one-line errors."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import hoprs
from hoprs import cli, configfile


def hoprs_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hoprs", *args], capture_output=True, text=True, cwd=cwd)


def test_paper_prints_summary() -> None:
    done = hoprs_cli("paper")
    assert done.returncode == 0, done.stderr
    for line in ("cost", "energy", "final state", "target", "final error", "u(0)", "u(T)", "evaluations", "wall time"):
        assert line in done.stdout
    assert done.stderr == ""  # no progress bar when stderr is not a terminal


def test_config_prints_the_paper_configuration() -> None:
    done = hoprs_cli("config")
    assert done.returncode == 0
    config = configfile.loads(done.stdout)
    assert config.problem == hoprs.Problem() and config.swarm == hoprs.Swarm() and config.seed == 0


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    done = hoprs_cli("paper", "--out", str(out), "--seed", "3")
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stdout and "final error" in done.stdout
    return out


def assert_same_run(a: hoprs.Result, b: hoprs.Result) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "wall_time":
            continue
        if isinstance(x, np.ndarray):
            assert x.tobytes() == y.tobytes(), f.name
        elif isinstance(x, float) and np.isnan(x):
            assert np.isnan(y), f.name
        else:
            assert x == y, f.name


def test_paper_out_writes_result_config_figures_and_animation(paper_out: Path) -> None:
    names = {p.name for p in paper_out.iterdir()}
    assert names == {cli.RESULT, cli.CONFIG, *cli.FIGURES.values()}
    for name in cli.FIGURES.values():
        data = (paper_out / name).read_bytes()
        assert len(data) > 10_000 and data[:4] in (b"\x89PNG", b"GIF8"), name
    result = hoprs.Result.load(paper_out / cli.RESULT)
    # The same run as hoprs.optimize(): polished, with its default swarm.
    assert result.seed == 3 and result.problem == hoprs.Problem() and result.swarm == hoprs.planning.POLISHED_SWARM
    assert configfile.load(paper_out / cli.CONFIG).seed == 3


def test_the_saved_configuration_reruns_bit_for_bit(paper_out: Path, tmp_path: Path) -> None:
    done = hoprs_cli("run", str(paper_out / cli.CONFIG), "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert {p.name for p in tmp_path.iterdir()} == {cli.RESULT, cli.CONFIG}
    assert_same_run(hoprs.Result.load(paper_out / cli.RESULT), hoprs.Result.load(tmp_path / cli.RESULT))
    assert (tmp_path / cli.CONFIG).read_text() == (paper_out / cli.CONFIG).read_text()


def test_run_seed_and_out_from_file_and_flags(tmp_path: Path) -> None:
    config = tmp_path / "study.toml"
    config.write_text('[swarm]\niterations = 30\n[run]\nseed = 4\nout = "results"\npolish = false\n')
    # 30 iterations of the pure PSO miss the target: the run exits 1 with one line, and writes what it made.
    done = hoprs_cli("run", str(config), "--plot")
    assert done.returncode == 1 and done.stderr.count("\n") == 1
    assert done.stderr.startswith("hoprs: plan failed: not converged: the target is missed by")
    assert "status        not converged: the target is missed by" in done.stdout.splitlines()[1]
    saved = hoprs.Result.load(tmp_path / "results" / cli.RESULT)
    assert saved.seed == 4 and len(saved.history) == 30 and not saved.polished
    assert (tmp_path / "results" / cli.FIGURES["animation"]).exists()
    assert hoprs_cli("run", str(config), "--seed", "9", "--out", str(tmp_path / "other")).returncode == 1
    other = hoprs.Result.load(tmp_path / "other" / cli.RESULT)
    assert other.seed == 9 and not np.array_equal(other.params, saved.params)
    direct = hoprs.optimize(swarm=hoprs.Swarm(iterations=30), seed=9, polish=False)
    assert_same_run(direct, other)


def test_plot_writes_figures_of_a_saved_result(paper_out: Path, tmp_path: Path) -> None:
    done = hoprs_cli("plot", str(paper_out / cli.RESULT), "--out", str(tmp_path / "figs"))
    assert done.returncode == 0, done.stderr
    assert {p.name for p in (tmp_path / "figs").iterdir()} == set(cli.FIGURES.values())


def test_export_csv_and_json(paper_out: Path, tmp_path: Path) -> None:
    result = str(paper_out / cli.RESULT)
    done = hoprs_cli("export", result, "--rate", "50", "--format", "csv")
    assert done.returncode == 0 and done.stderr == ""
    lines = done.stdout.splitlines()
    assert lines[0] == "t,u1,u2,psi,l,theta" and len(lines) == 1 + 251
    assert hoprs_cli("export", result, "--format", "json", "--out", str(tmp_path / "u.json")).returncode == 0
    document = json.loads((tmp_path / "u.json").read_text())
    assert len(document["controls"]["u1"]["pieces"]) == 5
    done = hoprs_cli("export", result, "--rate", "1.1")
    assert done.returncode == 0 and len(done.stdout.splitlines()) == 1 + 7  # 6 steps of 1/1.2 s
    assert done.stderr.startswith("hoprs: note: 1.1 Hz does not divide T = 5 s") and "1.2 Hz" in done.stderr


def one_line_error(done: subprocess.CompletedProcess[str], code: int, *words: str) -> None:
    assert done.returncode == code, (done.returncode, done.stderr)
    assert done.stderr.startswith("hoprs") and done.stderr.count("\n") == 1, done.stderr
    assert "Traceback" not in done.stderr
    for word in words:
        assert word in done.stderr, (word, done.stderr)


def test_bad_usage_exits_2_with_one_line() -> None:
    one_line_error(hoprs_cli("nonsense"), 2, "hoprs: error: argument COMMAND")
    one_line_error(hoprs_cli("paper", "--seed", "-1"), 2, "--seed")
    one_line_error(hoprs_cli("export", "r.npz", "--rate", "0"), 2, "--rate")
    one_line_error(hoprs_cli("run"), 2, "CONFIG.toml")


def test_bad_configuration_exits_2_naming_file_and_key(tmp_path: Path) -> None:
    config = tmp_path / "bad.toml"
    config.write_text("[problem]\npenalty = -3.0\n")
    one_line_error(hoprs_cli("run", str(config)), 2, str(config), "[problem] penalty")
    config.write_text("[swarm]\nparticels = 3\n")
    one_line_error(hoprs_cli("run", str(config)), 2, "[swarm] particels: unknown key")
    config.write_text("[run]\nsamples = 1\n")  # checked by optimize() itself, before any work
    one_line_error(hoprs_cli("run", str(config)), 2, f"{config}: [run] samples must be")
    one_line_error(hoprs_cli("run", str(tmp_path / "none.toml")), 2, "none.toml", "cannot read")
    one_line_error(hoprs_cli("plot", str(tmp_path / "none.npz")), 2, "none.npz")
    (tmp_path / "junk.npz").write_text("junk")
    one_line_error(hoprs_cli("export", str(tmp_path / "junk.npz"), "--rate", "10"), 2, "not a hoprs result")


def test_csv_export_needs_a_rate(paper_out: Path) -> None:
    one_line_error(hoprs_cli("export", str(paper_out / cli.RESULT), "--format", "csv"), 2, "--rate")


def test_failure_while_working_exits_1_and_debug_shows_the_traceback(paper_out: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    args = ("plot", str(paper_out / cli.RESULT), "--out", str(blocker / "figs"))
    one_line_error(hoprs_cli(*args), 1, "hoprs: error:")
    done = hoprs_cli("--debug", *args)
    assert (
        done.returncode == 1
        and "Traceback" in done.stderr
        and done.stderr.rstrip().splitlines()[-1].startswith("hoprs: error:")
    )
    assert hoprs_cli(*args[:1], "--debug", *args[1:]).returncode == 1  # --debug after the command too


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
def test_ctrl_c_exits_130(tmp_path: Path) -> None:
    config = tmp_path / "long.toml"
    config.write_text("[swarm]\niterations = 10000000\n[run]\npolish = false\n")
    # A shell that starts the suite in the background hands it SIGINT ignored, and Python then leaves it so in
    # the child: the child gets the default a terminal's Ctrl-C meets.
    child = subprocess.Popen(
        [sys.executable, "-m", "hoprs", "run", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert child.stdout is not None
    assert child.stdout.readline().startswith("hoprs run:")
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    # The bound is a hang's, not a latency's: on a machine loaded three times over the interrupt takes 9-12 s.
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130 and err.strip() == "hoprs: interrupted"


def test_main_returns_codes_in_process(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["config"]) == 0
    assert "[swarm]" in capsys.readouterr().out
    with pytest.raises(SystemExit) as raised:
        cli.main(["--help"])
    assert raised.value.code == 0


def test_an_infeasible_request_exits_1_with_one_line(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    config = configfile.Config(hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits(leg=None, speed=(0.1, 0.25)))))
    study.write_text(configfile.dumps(config))
    done = hoprs_cli("run", str(study))
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and "speed |u1| <= 0.1 rad/s is in the way" in done.stderr


def test_limits_round_trip_through_the_file_and_print_in_the_report(tmp_path: Path) -> None:
    limits = hoprs.Limits(leg=None, hip=(-1.0, 0.5), speed=(0.5, 0.4), acceleration=(1.0, 2.0))
    config = configfile.Config(hoprs.Problem(robot=hoprs.Robot(limits=limits)))
    text = configfile.dumps(config)
    assert "[limits]\nleg = []\nhip = [-1.0, 0.5]" in text
    assert configfile.loads(text).problem == config.problem
    study = tmp_path / "study.toml"
    study.write_text(text)
    done = hoprs_cli("run", str(study))
    assert done.returncode == 0, done.stderr
    for name in ("hip", "speed[0]", "speed[1]", "acceleration[0]", "acceleration[1]"):
        assert f"limit {name} in [" in done.stdout


def test_the_version_is_the_packages() -> None:
    import importlib.metadata

    done = hoprs_cli("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"hoprs {importlib.metadata.version('hoprs')}"
    assert hoprs.__version__ == importlib.metadata.version("hoprs")
