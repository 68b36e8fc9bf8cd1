"""Command-line defects of issue 23, each through the command line: one writer per folder,
single-file outputs that would overwrite another command's results, numbers and names that
gave tracebacks, and the small things (strict JSON, ``--out ''``, no empty folders left by
refused calls, a huge lesion string refused at once, the NeuroML claim of the docs)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.studies import StudyError, batch, study

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, **kwargs):
    return CliRunner().invoke(main, [str(a) for a in args], **kwargs)


def assert_refused(result, *texts, code=2):
    assert result.exit_code == code, (result.exit_code, result.output)
    assert "Traceback" not in result.output, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.output
    for text in texts:
        assert text in errors[0], result.output
    return errors[0]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    result = cli("run", "plus-maze", "--steps-per-stage", "20", "--out", out)
    assert result.exit_code == 0, result.output
    return out


# ------------------------------------------------------------------ 2. one writer per folder
HOLD = """
import sys, time
from neurorat._core.lock import folder_lock
with folder_lock(sys.argv[1], "test results"):
    print("held", flush=True)
    time.sleep(float(sys.argv[2]))
"""


@pytest.fixture
def holder(tmp_path):
    """A process holding the lock of a folder (as a running command would)."""
    processes = []

    def hold(folder, seconds=120.0):
        process = subprocess.Popen([sys.executable, "-c", HOLD, str(folder), str(seconds)],
                                   stdout=subprocess.PIPE, text=True)  # fmt: skip
        assert process.stdout.readline().strip() == "held"
        processes.append(process)
        return process

    yield hold
    for process in processes:
        process.kill()
        process.wait()


def test_a_second_writer_is_refused_at_once_naming_the_holder(tmp_path, holder, monkeypatch):
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    out = tmp_path / "busy"
    process = holder(out)
    commands = [
        ["run", "plus-maze", "--steps-per-stage", "20"],
        ["lesion", "--protocol", "selection", "--condition", "sham", "--seeds", "2"],
        ["maze"],
        ["selection"],
    ]
    for args in commands:
        error = assert_refused(cli(*args, "--out", out), "is in use by", f"pid {process.pid}")
        assert "wait for it to finish" in error
    with pytest.raises(StudyError, match=f"is in use by .*pid {process.pid}"):
        study("selection", ["sham"], 2, out=out)
    assert sorted(p.name for p in out.iterdir()) == [".neurorat.lock"]  # nothing else written


def test_a_killed_writers_lock_is_stale_not_obeyed(tmp_path, holder):
    out = tmp_path / "stale"
    process = holder(out)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert (out / ".neurorat.lock").exists()  # its record stays behind
    result = cli("lesion", "--protocol", "selection", "--condition", "sham", "--seeds", "2",
                 "--steps-per-stage", "50", "--resamples", "99", "--quiet", "--out", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "stopped without releasing it" in result.output and f"pid {process.pid}" in result.output
    assert not (out / ".neurorat.lock").exists()  # released at the end


def test_a_refused_command_leaves_no_folder(tmp_path):
    out = tmp_path / "a" / "b" / "study"
    assert_refused(cli("lesion", "--condition", "amygdla", "--out", out), "amygdala")
    assert not (tmp_path / "a").exists()


# -------------------------------------- 5. single-file outputs into another command's folder
def test_plot_never_overwrites_a_runs_own_figure(run_folder, tmp_path):
    before = (run_folder / "selection.png").read_bytes()
    for name in ("selection.png", "place_map.png"):
        result = cli("plot", run_folder / "recording.nc", "--kind", "heatmap", "--out",
                     run_folder / name)  # fmt: skip
        assert_refused(result, "belongs to the results of 'neurorat run'", name)
    assert (run_folder / "selection.png").read_bytes() == before
    beside = run_folder / "heatmap.png"  # a new name beside the run's files is fine
    result = cli("plot", run_folder / "recording.nc", "--kind", "heatmap", "--out", beside)
    assert result.exit_code == 0, result.output
    beside.unlink()
    refused = cli("describe", "--out", run_folder / "selection.png")
    assert_refused(refused, "belongs to the results of 'neurorat run'")


# --------------------------------------------------------------- 8. numbers and names
@pytest.mark.parametrize("seeds", ["²", "1,²", "٣", "1-²"])
def test_seeds_are_ascii_digits(tmp_path, seeds):
    assert_refused(cli("lesion", "--condition", "sham", "--seeds", seeds, "--out",
                       tmp_path / "s"), "cannot read seeds")  # fmt: skip
    assert not (tmp_path / "s").exists()


def test_neurorat_cores_must_be_ascii_digits(tmp_path):
    result = cli("maze", "--out", tmp_path / "m", env={"NEURORAT_CORES": "²"})
    assert_refused(result, "NEURORAT_CORES='²'", "a whole number of cores")


def test_long_path_components_are_usage_errors(run_folder, tmp_path):
    long = tmp_path / ("a" * 300)
    recording = run_folder / "recording.nc"
    for args in (
        ["run", "plus-maze", "--out", long],
        ["lesion", "--condition", "sham", "--out", long],
        ["plot", recording, "--kind", "heatmap", "--out", f"{long}.png"],
        ["plot", recording, "--kind", "heatmap", "--out", tmp_path / ("b" * 250 + ".png")],
        ["export", recording, "--out", long],
        ["describe", "--out", long / "d.png"],
    ):
        assert_refused(cli(*args), "bytes long")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_nir_export_too_big_for_memory_is_refused_before_building(tmp_path, monkeypatch):
    import importlib

    module = importlib.import_module("neurorat.models.gpr")
    built = []
    original = module.basal_ganglia

    def spy(*args, **kwargs):
        built.append(kwargs.get("neurons", "rate"))
        return original(*args, **kwargs)

    monkeypatch.setattr(module, "basal_ganglia", spy)
    result = cli("describe", "--circuit", "basal-ganglia", "--neurons", "lif",
                 "--neurons-per-channel", "2000", "--channels", "100", "--format", "nir",
                 "--out", tmp_path / "big.nir")  # fmt: skip
    assert_refused(result, "refusing the NIR export", "100 channels x 2000 neurons")
    assert "lif" not in built  # sized from the rate form: no pool was built
    assert not (tmp_path / "big.nir").exists()


# ------------------------------------------------------------------------- 12. small things
def test_metrics_json_is_standard_json(run_folder):
    def refuse(constant):
        raise AssertionError(f"metrics.json holds {constant}, which is not JSON")

    metrics = json.loads((run_folder / "metrics.json").read_text(), parse_constant=refuse)
    assert "recall_descending_fraction" in metrics  # NaN (no recall trial): null


@pytest.mark.parametrize(
    "args",
    [["run", "plus-maze"], ["lesion", "--condition", "sham"], ["maze"], ["selection"],
     ["describe"], ["export", "RECORDING"], ["plot", "RECORDING", "--kind", "heatmap"]],
)  # fmt: skip
def test_an_empty_out_is_refused(run_folder, tmp_path, monkeypatch, args):
    monkeypatch.chdir(tmp_path)
    args = [str(run_folder / "recording.nc") if a == "RECORDING" else a for a in args]
    assert_refused(cli(*args, "--out", ""), "the path is empty")
    assert list(tmp_path.iterdir()) == []


def test_refused_describe_and_plot_leave_no_empty_folder(run_folder, tmp_path):
    recording = run_folder / "recording.nc"
    cases = [
        ["describe", "--lesion", "bogus", "--out", tmp_path / "d" / "e" / "x.png"],
        ["describe", "--circuit", "rat", "--format", "neuroml", "--out",
         tmp_path / "n" / "o" / "x.nml"],
        ["plot", recording, "--kind", "selection", "--population", "bogus", "--out",
         tmp_path / "p" / "q" / "x.png"],
    ]  # fmt: skip
    for args in cases:
        assert cli(*args).exit_code == 2
    assert list(tmp_path.iterdir()) == []


def test_a_lesion_of_thousands_of_terms_is_refused_at_once(tmp_path):
    spec = "+".join(f"stn@{2 * i + 1}:{2 * i + 2}steps" for i in range(5000))
    result = cli("lesion", "--condition", spec, "--out", tmp_path / "l")
    assert_refused(result, "at most 1000 terms", "has 5000")
    assert not (tmp_path / "l").exists()


def test_the_docs_do_not_claim_the_whole_brain_exports_to_neuroml(tmp_path):
    text = (ROOT / "docs" / "basal_ganglia.md").read_text()
    assert "(the basal ganglia, the rat's whole brain) can be written" not in text
    result = cli("describe", "--circuit", "rat", "--format", "neuroml", "--out",
                 tmp_path / "rat.nml")  # fmt: skip
    error = assert_refused(result, "plastic")
    quoted = error.split(": ", 2)[-1]
    assert quoted in " ".join(text.split()), "docs/basal_ganglia.md quotes the refusal"


def test_the_lock_is_released_when_a_command_ends(run_folder):
    assert not (run_folder / ".neurorat.lock").exists()


# ------------------------------------------------- 6. every output name checked before writing
def test_export_of_a_study_checks_every_name_before_writing(tmp_path):
    study_out = tmp_path / "study"
    long_name = "x" * 300
    result = cli("lesion", "--protocol", "selection", "--condition", "sham", "--condition",
                 f"{long_name}:stn", "--condition", "Half:stn=0.5", "--condition",
                 "half:stn=0.25", "--seeds", "2", "--record", "--steps-per-stage", "50",
                 "--resamples", "99", "--quiet", "--out", study_out)  # fmt: skip
    assert result.exit_code == 0, result.output
    out = tmp_path / "nwb"
    exported = cli("export", study_out / "study.nc", "--out", out)
    assert exported.exit_code == 0, exported.output
    names = sorted(p.name for p in out.glob("*.nwb"))
    assert len(names) == 4 * 2, names
    assert all(len(n.encode()) <= 200 for n in names), names
    assert len({n.lower() for n in names}) == len(names), names  # distinct, ignoring case
    assert any(n.startswith("study_" + "x" * 50) for n in names), names


def test_export_names_are_made_short_safe_and_unique():
    from neurorat.exchange.nwb import file_names

    runs = [{"labels": {}, "condition": c, "seed": 0} for c in
            ("a" * 400, "a" * 400 + "b", "A/b", "a-b", "stn", "STN", "stn")]  # fmt: skip
    names = file_names(runs, "rec")
    assert len(set(n.lower() for n in names)) == len(names)
    assert all(len(n) <= 200 and set(n) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                               "0123456789.=+-_") for n in names), names  # fmt: skip


# ---------------------------------------------------------------------------- 7. leftovers
def test_a_killed_runs_leftovers_are_removed_when_the_folder_is_next_used(tmp_path):
    out = tmp_path / "run"
    first = cli("run", "plus-maze", "--steps-per-stage", "20", "--out", out)
    assert first.exit_code == 0, first.output
    spool = out / ".recording.nc.chunks-k1ll3d"  # what a SIGKILLed run leaves
    spool.mkdir()
    (spool / "chunk-0000000000.npz").write_bytes(b"\0" * 1000)
    (out / ".metrics.json.abcd1234.tmp").write_text("{")
    again = cli("run", "plus-maze", "--steps-per-stage", "20", "--out", out)
    assert again.exit_code == 0, again.output
    assert not spool.exists() and not (out / ".metrics.json.abcd1234.tmp").exists()
    assert "removed what an interrupted command left" in again.output


@pytest.mark.skipif(sys.platform != "linux", reason="needs bash's ulimit -f")
@pytest.mark.parametrize("limit_kb", [600, 2000])
def test_a_file_size_limit_is_one_line(tmp_path, limit_kb):
    out = tmp_path / "run"
    code = "import sys; from neurorat.cli import main; main(sys.argv[1:], prog_name='neurorat')"
    command = (f"ulimit -f {limit_kb}; exec {sys.executable} -c \"{code}\" run plus-maze "
               f"--steps-per-stage 300 --out {out}")  # fmt: skip
    result = subprocess.run(["bash", "-c", command], capture_output=True, text=True,
                            timeout=600)  # fmt: skip
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "File too large" in errors[0] and "ulimit -f" in errors[0]
    assert sorted(p.name for p in out.iterdir()) == ["neurorat.json"]  # nothing half-written


# ---------------------------------------------- 11. hand-edited manifests, outputs replaced
@pytest.fixture
def selection_study(tmp_path):
    out = tmp_path / "study"
    args = ["lesion", "--protocol", "selection", "--condition", "sham", "--condition", "stn",
            "--seeds", "2", "--steps-per-stage", "50", "--resamples", "99", "--quiet",
            "--out", out]  # fmt: skip
    result = cli(*args)
    assert result.exit_code == 0, result.output
    return out, args


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda m: m.pop("conditions"), "'conditions' is a required property"),
        (lambda m: m.update(conditions={}), "conditions"),
        (lambda m: m["conditions"].update(stn=5), "conditions.stn"),
        (lambda m: m["conditions"]["stn"].update(lesion=["stn"]), "conditions.stn.lesion"),
        (lambda m: m["conditions"]["stn"].update(lesion="gpe"), "the key of condition 'stn'"),
        (lambda m: m.update(seeds=[-1, 0]), "seeds"),
        (lambda m: m.update(seeds={"start": -3, "stop": 2}), "seeds"),
        (lambda m: m.update(record="yes"), "record"),
        (lambda m: m.update(protocol="maze"), "protocol"),
    ],
)
def test_a_hand_edited_manifest_is_refused_with_one_line(selection_study, monkeypatch, edit,
                                                          message):  # fmt: skip
    out, args = selection_study
    manifest = json.loads((out / "manifest.json").read_text())
    edit(manifest)
    (out / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    assert_refused(cli(*args), "manifest.json", message)


def test_a_manifest_that_is_a_list_is_refused(selection_study):
    out, args = selection_study
    (out / "manifest.json").write_text("[1, 2]")
    assert_refused(cli(*args), "manifest.json", "not a neurorat study manifest")


@pytest.mark.parametrize("name", ["study.nc", "summary.csv", "study.png"])
def test_an_output_replaced_by_a_folder_is_refused_before_the_work(selection_study, monkeypatch,
                                                                   name):  # fmt: skip
    out, args = selection_study
    (out / name).unlink()
    (out / name).mkdir()
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    assert_refused(cli(*args, "--condition", "gpe"), name, "is a folder")
