"""The headsway command against the lab fixture and on a synthetic trial."""

import json

import numpy as np
import pytest

from headsway.adapters.cli import main
from headsway.experiment.stimulus import lab_stimulus
from headsway.formats.angles_table import write_angles_table
from headsway.formats.two_column import read_two_column_csv
from headsway.model.parameters import NeckParams
from headsway.twin.synthetic import synthetic_trial


def test_prts_lab_profile_equals_the_lab_file(tmp_path, comtest):
    out = tmp_path / "stim.csv"
    assert main(["prts", "--profile", "lab", "--pp-deg", "1", "-o", str(out)]) == 0
    t, v = read_two_column_csv(out)
    np.testing.assert_allclose(t, comtest["time"], atol=1e-9)
    assert np.max(np.abs(v - comtest["stimulus"])) < 1e-5
    # and in the lab file's layout, byte for byte
    assert out.read_bytes() == (comtest["dir"] / "prtsShort_1.csv").read_bytes()


def test_prts_other_stimuli(tmp_path):
    out = tmp_path / "s.csv"
    assert (
        main(
            [
                "prts",
                "--states",
                "242",
                "--pp-deg",
                "0.5",
                "--cycles",
                "2",
                "--profile",
                "plain",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    _, v = read_two_column_csv(out)
    assert v.size == 2 * 242 * 25 + 1
    assert np.ptp(v) == pytest.approx(0.5, rel=1e-12)
    out2 = tmp_path / "s2.csv"
    assert main(["prts", "--fs", "200", "-o", str(out2)]) == 0
    t2, v2 = read_two_column_csv(out2)
    assert np.diff(t2).mean() == pytest.approx(0.005)
    np.testing.assert_allclose(
        v2[::2], lab_stimulus(1.0).commanded_profile(), atol=5e-6
    )  # 5 decimals


def test_frf_lab_method_reproduces_the_lab_frf(tmp_path, comtest):
    out = tmp_path / "frf.tsv"
    d = comtest["dir"]
    rc = main(
        [
            "frf",
            "--stimulus",
            str(d / "prtsShort_1.csv"),
            "--response",
            str(d / "com_PRTS_Sample_np_PF_110208_a1_1_c_z.csv"),
            "--fs",
            "100",
            "--method",
            "lab",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    lines = out.read_text().splitlines()
    assert lines[0].split("\t") == ["freq_hz", "re", "im", "gain", "phase_deg", "coherence"]
    rows = np.array([[float(x) for x in ln.split("\t")] for ln in lines[1:]])
    H = rows[:, 1] + 1j * rows[:, 2]
    assert np.max(np.abs(H - comtest["H"])) < 1e-5
    np.testing.assert_allclose(rows[:, 3], np.abs(H))
    assert np.all(np.abs(np.diff(rows[:, 4])) < 180)  # unwrapped


def test_frf_writes_the_labs_eurobench_indicator(tmp_path, comtest):
    """``--eurobench``: the lab's trial's FRF in the layout of the lab's own
    pi_prts_frf.yaml (the same keys, the same text but for the digits), its values the
    lab's within the FRF tolerance."""
    import re

    import yaml

    d = comtest["dir"]
    out = tmp_path / "pi_prts_frf.yaml"
    args = ["frf", "--stimulus", str(d / "prtsShort_1.csv"), "--response",
            str(d / "com_PRTS_Sample_np_PF_110208_a1_1_c_z.csv"), "--fs", "100",
            "--method", "lab"]  # fmt: skip
    assert main([*args, "--eurobench", str(out)]) == 0
    lab_text = (d / "pi_prts_frf.yaml").read_text()
    mine_text = out.read_text()

    def shape(t):
        return re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", t)

    assert shape(mine_text) == shape(lab_text)
    mine, lab = yaml.safe_load(mine_text), yaml.safe_load(lab_text)
    assert mine.keys() == lab.keys() and mine["type"] == lab["type"] == "vector"
    assert mine["label"] == lab["label"] == ["FRF"]
    H = np.array([complex(v) for v in mine["value"]])
    assert H.size == comtest["H"].size and np.max(np.abs(H - comtest["H"])) < 1e-5
    # -o and --eurobench together; neither is refused
    both = tmp_path / "frf.tsv"
    assert main([*args, "-o", str(both), "--eurobench", str(tmp_path / "b.yaml")]) == 0
    assert both.exists() and (tmp_path / "b.yaml").read_text() == mine_text
    assert main(args) == 2


def test_fit_writes_the_documented_json(tmp_path):
    truth = NeckParams(8.48, 1.50, 13.58, 2.38, 0.90, 0.036)
    st = lab_stimulus(0.5)
    tr = synthetic_trial(truth, st, vision="EO", seed=2, onset_s=1.8123)
    t0 = 12.5  # the table's time need not start at 0: onset_s is absolute
    table = tmp_path / "trial.tsv.gz"
    write_angles_table(
        table,
        {
            "fs_hz": 100.0,
            "amplitude_deg": 0.5,
            "subject": "S01",
            "vision": "EO",
            "trial": 1,
            "onset_s": t0 + tr.onset_s,
        },
        {
            "time_s": t0 + tr.t_s,
            "stimulus_deg": tr.stimulus_deg,
            "legs_deg": tr.legs_deg,
            "trunk_deg": tr.trunk_deg,
            "head_deg": tr.head_deg,
        },
    )
    out = tmp_path / "fit.json"
    assert main(["fit", "--trial", str(table), "--variant", "ii", "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["variant"] == "ii"
    assert set(d["params"]) == {"K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s", "theta_G_deg"}
    assert d["converged"] is True and d["n_evals"] > 0
    for k, v in truth.to_edge().items():
        assert d["params"][k] == pytest.approx(v, rel=0.01, abs=1e-9), k


def test_fit_with_variants_from_a_config(tmp_path):
    truth = NeckParams(8.48, 1.50, 13.58, 2.38, 0.90, 0.036)
    st = lab_stimulus(1.0)
    tr = synthetic_trial(truth, st, vision="EC", seed=2, onset_s=1.5)
    table = tmp_path / "trial.tsv"
    write_angles_table(
        table,
        {"fs_hz": 100.0, "amplitude_deg": 1.0},
        {
            "time_s": tr.t_s,
            "stimulus_deg": tr.stimulus_deg,
            "legs_deg": tr.legs_deg,
            "trunk_deg": tr.trunk_deg,
            "head_deg": tr.head_deg,
        },
    )
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(
        "variants:\n  stiff:\n    theta_fs_deg_s: 0.065\n"
        "    free: [K_P, K_D, K_PP, K_PD, delay_s]\n"
        "    fixed: {K_G: 0.9, theta_G_deg: 0.0}\n"
    )
    out = tmp_path / "fit.json"
    assert (
        main(
            [
                "fit",
                "--trial",
                str(table),
                "--variant",
                "stiff",
                "--config",
                str(cfg),
                "-o",
                str(out),
            ]
        )
        == 0
    )
    d = json.loads(out.read_text())
    assert d["params"]["K_G"] == 0.9
    assert d["params"]["K_PP"] == pytest.approx(13.58, rel=0.01)


@pytest.mark.parametrize(
    "argv,match",
    [
        (["prts", "--states", "81", "-o", "{d}/x.csv"], "--states"),
        (
            [
                "frf",
                "--stimulus",
                "{d}/missing.csv",
                "--response",
                "{d}/missing.csv",
                "-o",
                "{d}/x",
            ],
            "no such file",
        ),
        (["fit", "--trial", "{d}/missing.tsv", "-o", "{d}/x.json"], "no such file"),
        (["fit", "--trial", "{d}/t.tsv", "--variant", "iv", "-o", "{d}/x.json"], "unknown variant"),
    ],
)
def test_errors_are_one_line_and_exit_2(tmp_path, capsys, argv, match):
    (tmp_path / "t.tsv").write_text("# fs_hz: 100\n# amplitude_deg: 1\ntime_s\n")
    rc = main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert match in err and err.count("\n") == 1
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "x.csv").exists()


def test_frf_refuses_signals_at_different_rates(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("".join(f"{k / 100:.3f},{k % 7}\n" for k in range(6500)))
    b.write_text("".join(f"{k / 50:.3f},{k % 5}\n" for k in range(6500)))
    rc = main(["frf", "--stimulus", str(a), "--response", str(b), "-o", str(tmp_path / "f.tsv")])
    assert rc == 2
    assert "different rates" in capsys.readouterr().err


# ------------------------------------------------------------------ headsway stage
def _angles_table(path):
    st = lab_stimulus(1.0)
    tr = synthetic_trial(NeckParams(8.48, 1.50, 13.58, 2.38, 0.90, 0.036), st, seed=4)
    write_angles_table(
        path,
        {"fs_hz": 100.0, "amplitude_deg": 1.0, "onset_s": tr.onset_s},
        {
            "time_s": tr.t_s,
            "stimulus_deg": tr.stimulus_deg,
            "legs_deg": tr.legs_deg,
            "trunk_deg": tr.trunk_deg,
            "head_deg": tr.head_deg,
        },
    )


def _plain():
    from headsway.adapters.config import settings

    s = settings({})
    return {n: s.plain(n) for n in ("stimulus", "frf")}


def test_stage_runs_the_stage_function_and_logs_its_command_line(tmp_path, capsys):
    """``headsway stage frf JSON`` writes what ``headsway.adapters.stages.frf`` writes (the shell
    rules' adapter adds nothing), the first line of its log is the command itself, and an
    ``@FILE`` argument is the same as the JSON inline."""
    from headsway.adapters.plain import call
    from headsway.adapters.stages.frf import frf

    table = tmp_path / "a.tsv.gz"
    _angles_table(table)
    p = _plain()
    call(frf, str(table), str(tmp_path / "direct.tsv"), stimulus=p["stimulus"], frf=p["frf"])
    args = {
        "angles_path": str(table),
        "out_frf": str(tmp_path / "cmd.tsv"),
        "stimulus": p["stimulus"],
        "frf": p["frf"],
    }
    assert main(["stage", "frf", json.dumps(args)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("headsway stage frf '{") and len(err) == 1
    assert (tmp_path / "cmd.tsv").read_bytes() == (tmp_path / "direct.tsv").read_bytes()
    (tmp_path / "args.json").write_text(json.dumps(dict(args, out_frf=str(tmp_path / "f.tsv"))))
    assert main(["stage", "frf", f"@{tmp_path / 'args.json'}"]) == 0
    assert (tmp_path / "f.tsv").read_bytes() == (tmp_path / "direct.tsv").read_bytes()
    # paths as NAME=PATH words, as the workflow's shell rules pass them
    words = {k: v for k, v in args.items() if k in ("stimulus", "frf")}
    out = tmp_path / "words.tsv"
    assert main(["stage", "frf", json.dumps(words), f"angles_path={table}", f"out_frf={out}"]) == 0
    assert out.read_bytes() == (tmp_path / "direct.tsv").read_bytes()


@pytest.mark.parametrize(
    "argv,says",
    [
        (["stage"], "usage"),
        (["stage", "frf"], "one JSON object"),
        (["stage", "frf", "{not json"], "not valid JSON"),
        (["stage", "frf", "[1, 2]"], "JSON object"),
        (["stage", "nosuch", "{}"], "no stage 'nosuch'"),
        (["stage", "_refit", "{}"], "no stage '_refit'"),
        (["stage", "frf", '{"angles_path": "a", "bogus": 1}'], "bogus"),
        (["stage", "frf", '{"angles_path": "a"}'], "out_frf"),
        (["stage", "frf", "--threads", "0", "{}"], "--threads"),
        (["stage", "frf", "--threads", "two", "{}"], "--threads"),
        (["stage", "frf", "@/nonexistent/args.json"], "/nonexistent/args.json"),
        (["stage", "frf", '{"angles_path": "a"}', "angles_path=b"], "given twice"),
        (["stage", "frf", "{}", "no-equals-sign"], "NAME=PATH"),
        (["stage", "frf", "{}", "out frf=x"], "NAME=PATH"),
        (
            ["stage", "frf", '{"angles_path": "/nonexistent/a.tsv", "out_frf": "o.tsv", '
             '"stimulus": {}, "frf": {}}'],
            "/nonexistent/a.tsv",
        ),
    ],
)  # fmt: skip
def test_stage_refuses_a_wrong_command_with_one_line_naming_it(argv, says, capsys, tmp_path):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("headsway stage "), err
    assert says in err[-1], err[-1]
    assert "Traceback" not in "\n".join(err)


def test_the_stage_command_as_a_process_ends_with_its_status_and_all_it_printed(tmp_path):
    """A ``headsway stage`` process ends without Python's teardown (cli._end_process):
    what it printed is all there (standard output is block-buffered into a pipe), its
    status is the stage's, and its output is the in-process stage's."""
    import os
    import subprocess
    import sys

    from headsway.adapters.plain import call
    from headsway.adapters.stages.frf import frf

    cmd = [sys.executable, "-m", "headsway", "stage"]
    buffered = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    r = subprocess.run([*cmd, "--help"], capture_output=True, text=True, env=buffered)
    assert r.returncode == 0 and r.stdout.rstrip().endswith("[NAME=PATH ...]"), r
    table = tmp_path / "a.tsv.gz"
    _angles_table(table)
    p = _plain()
    call(frf, str(table), str(tmp_path / "direct.tsv"), stimulus=p["stimulus"], frf=p["frf"])
    words = [f"angles_path={table}", f"out_frf={tmp_path / 'cmd.tsv'}"]
    args = json.dumps({"stimulus": p["stimulus"], "frf": p["frf"]})
    r = subprocess.run([*cmd, "frf", args, *words], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("headsway stage frf ") and len(r.stderr.splitlines()) == 1
    assert (tmp_path / "cmd.tsv").read_bytes() == (tmp_path / "direct.tsv").read_bytes()
    r = subprocess.run([*cmd, "frf", "{}", "angles_path=/nonexistent.tsv"], capture_output=True,
                       text=True)  # fmt: skip
    assert r.returncode == 2 and r.stderr.splitlines()[-1].startswith("headsway stage frf: error")


# ------------------------------------------------------------------ hostile use of the tools
def _run(argv):
    """(status, stderr lines) of the command, in-process; argparse's exits included."""
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as e:
            rc = e.code
    return rc, err.getvalue().strip().splitlines()


@pytest.fixture
def files(tmp_path):
    import gzip
    import os

    stim = tmp_path / "stim.csv"
    assert main(["prts", "-o", str(stim)]) == 0
    data = gzip.compress(stim.read_bytes())
    (tmp_path / "cut.csv.gz").write_bytes(data[: len(data) // 2])
    (tmp_path / "garbage.csv").write_bytes(os.urandom(300))
    table = tmp_path / "a.tsv"
    _angles_table(table)
    text = table.read_text().splitlines()
    (tmp_path / "cut.tsv").write_text("\n".join(text[:-1]) + "\n" + text[-1][:5])
    (tmp_path / "neg.tsv").write_text(
        "\n".join(ln.replace("# amplitude_deg: 1.0", "# amplitude_deg: -1") for ln in text)
    )
    head = [ln for ln in text if ln.startswith("#")]
    (tmp_path / "short.tsv").write_text("\n".join(text[: len(head) + 1 + 3000]) + "\n")
    return tmp_path


@pytest.mark.parametrize(
    "argv,says",
    [
        (["prts", "--fs", "1e9", "-o", "{d}/o.csv"], "--fs"),
        (["prts", "--fs", "0.001", "-o", "{d}/o.csv"], "--fs"),
        (["prts", "--pp-deg", "1e300", "-o", "{d}/o.csv"], "--pp-deg"),
        (["prts", "--pp-deg", "nan", "-o", "{d}/o.csv"], "--pp-deg"),
        (["prts", "--cycles", "1000000", "-o", "{d}/o.csv"], "--cycles"),
        (["prts", "--fs", "fast", "-o", "{d}/o.csv"], "--fs"),
        (["prts", "-o", "{d}/nodir/o.csv"], "nodir"),
        (["prts", "-o", "/dev/null"], "not a regular file"),
        (["frf", "--stimulus", "{d}/cut.csv.gz", "--response", "{d}/stim.csv", "-o", "{d}/o.tsv"],
         "cut.csv.gz"),
        (["frf", "--stimulus", "{d}/garbage.csv", "--response", "{d}/stim.csv", "-o", "{d}/o.tsv"],
         "garbage.csv"),
        (["frf", "--stimulus", "{d}/stim.csv", "--response", "{d}/stim.csv", "-o", "{d}/stim.csv"],
         "is the input"),
        (["fit", "--trial", "{d}/a.tsv", "--starts", "0", "-o", "{d}/f.json"], "--starts"),
        (["fit", "--trial", "{d}/a.tsv", "--seed", "-1", "-o", "{d}/f.json"], "--seed"),
        (["fit", "--trial", "{d}/cut.tsv", "-o", "{d}/f.json"], "cut.tsv"),
        (["fit", "--trial", "{d}/a.tsv", "-o", "{d}/a.tsv"], "is the input"),
        (["fit", "--trial", "{d}/a.tsv", "--variant", "nosuch", "-o", "{d}/f.json"], "nosuch"),
        (["fit", "--trial", "{d}/neg.tsv", "-o", "{d}/f.json"],
         "neg.tsv: header key amplitude_deg"),
        (["fit", "--trial", "{d}/short.tsv", "-o", "{d}/f.json"],
         "short.tsv: only 1 whole stimulus cycle"),
    ],
)  # fmt: skip
def test_the_tools_refuse_nonsense_with_one_line(files, argv, says):
    argv = [a.format(d=files) for a in argv]
    before = {p: p.read_bytes() for p in files.iterdir() if p.is_file()}
    rc, err = _run(argv)
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith(f"headsway {argv[0]}: error:") and says in err[0], err
    assert "Traceback" not in err[0]
    after = {p: p.read_bytes() for p in files.iterdir() if p.is_file()}
    assert after == before  # nothing written, nothing overwritten


def test_the_tools_refuse_a_wrong_config_naming_the_key(files):
    for text, says in [
        ("fit: [1, 2\n", "not valid YAML"),
        ("fit: 5\n", "config key fit: expected a mapping"),
        ("fit: {n_starts: abc}\n", "config key fit.n_starts: expected a whole number"),
        ("stimulus: {n_stages: 5}\n", "config key stimulus"),
        ("variants: {ii: 3}\n", "config key variants.ii: variant 'ii': expected a mapping"),
        (
            "variants: {vx: {theta_fs_deg_s: 0.1, free: 3}}\n",
            "config key variants.vx: variant 'vx': free takes a list of parameter names",
        ),
        (
            "variants: {vx: {theta_fs_deg_s: 0.1, bounds: {K_P: 3}}}\n",
            "config key variants.vx: variant 'vx': bounds takes",
        ),
        ("variants: {vx: {theta_fs_deg_s: x}}\n", "variant 'vx': theta_fs_deg_s takes a number"),
        (
            "variants: {vx: {theta_fs_deg_s: 0.1, nests: nosuch}}\n",
            "variant 'vx' nests unknown variant 'nosuch'",
        ),
    ]:
        cfg = files / "c.yaml"
        cfg.write_text(text)
        rc, err = _run(["fit", "--trial", str(files / "a.tsv"), "--config", str(cfg),
                        "-o", str(files / "f.json")])  # fmt: skip
        assert rc == 2 and len(err) == 1 and says in err[0], (text, err)


def test_a_spiking_or_constant_head_is_refused_not_fitted(tmp_path):
    from headsway.formats.angles_table import read_angles_table

    _angles_table(tmp_path / "a.tsv")
    tab = read_angles_table(tmp_path / "a.tsv")
    for name, change in [("spike", lambda h: h.__setitem__(3000, 1e6)), ("zero", None)]:
        cols = {k: v.copy() for k, v in tab.columns.items()}
        if change is None:
            cols["head_deg"][:] = 0.0
        else:
            change(cols["head_deg"])
        write_angles_table(tmp_path / f"{name}.tsv", tab.meta, cols)
        rc, err = _run(["fit", "--trial", str(tmp_path / f"{name}.tsv"), "-o",
                        str(tmp_path / "f.json")])  # fmt: skip
        assert rc == 2 and len(err) == 1 and "head_deg" in err[0], err
        assert not (tmp_path / "f.json").exists()


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _fuzz(n: int):
    """Hypothesis settings of the command's fuzz tests: ``n`` cases, derandomized so that
    CI runs the cases seen passing (to explore others: ``derandomize=False`` and
    ``pytest --hypothesis-seed=N``; 31 such seeds passed, docs/reliability.md)."""
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )


_NUM = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["0", "-1", "1e300", "1e-300", "x", "", "100", "12.5"]),
)


@_fuzz(60)
@given(
    pp=_NUM,
    fs=st.one_of(st.none(), _NUM),
    cycles=st.one_of(st.none(), st.integers(-5, 10**7).map(str), st.just("two")),
    states=st.sampled_from(["80", "242", "81", "-1", "x"]),
    profile=st.sampled_from(["lab", "plain", "other"]),
)
def test_fuzz_prts_gives_a_valid_file_or_one_line(tmp_path, pp, fs, cycles, states, profile):
    """Every outcome: exit 0 and a readable profile, or exit 2 and one line."""
    from headsway.formats.two_column import read_two_column_csv

    out = tmp_path / "fz.csv"
    out.unlink(missing_ok=True)
    argv = ["prts", "--pp-deg", str(pp), "--states", states, "--profile", profile, "-o", str(out)]
    if fs is not None:
        argv += ["--fs", str(fs)]
    if cycles is not None:
        argv += ["--cycles", cycles]
    rc, err = _run(argv)
    if rc == 0:
        t, v = read_two_column_csv(out)
        assert t.size > 10 and np.all(np.isfinite(v))
    else:
        assert rc == 2 and len(err) == 1 and err[0].startswith("headsway prts: error:"), err
        assert not out.exists()


@_fuzz(40)
@given(
    cut=st.integers(0, 4000),
    junk=st.binary(max_size=40),
    fs=st.one_of(st.none(), _NUM),
    method=st.sampled_from(["onset", "lab"]),
)
def test_fuzz_frf_gives_a_valid_table_or_one_line(files, cut, junk, fs, method):
    """A damaged stimulus file (cut short, bytes appended) and wild options."""
    stim = (files / "stim.csv").read_bytes()
    bad = files / "fz_stim.csv"
    bad.write_bytes(stim[: len(stim) - cut] + junk)
    out = files / "fz.tsv"
    out.unlink(missing_ok=True)
    argv = ["frf", "--stimulus", str(bad), "--response", str(files / "stim.csv"),
            "--method", method, "-o", str(out)]  # fmt: skip
    if fs is not None:
        argv += ["--fs", str(fs)]
    rc, err = _run(argv)
    if rc == 0:
        lines = out.read_text().splitlines()
        body = [ln for ln in lines if not ln.startswith("#")]
        assert body[0].split("\t")[0] == "freq_hz" and len(body) > 5
        assert "nan" not in out.read_text().lower()
    else:
        assert rc == 2 and len(err) == 1 and err[0].startswith("headsway frf: error:"), err
        assert not out.exists()


def _damaged_table(text: str, key: str | None, value: str, cut: int, junk: bytes,
                   cell: int | None) -> bytes:  # fmt: skip
    lines = text.splitlines()
    if key is not None:
        lines = [f"# {key}: {value}" if ln.startswith(f"# {key}:") else ln for ln in lines]
    if cell is not None:  # one data value replaced
        body = [i for i, ln in enumerate(lines) if ln and not ln.startswith("#")][1:]
        i = body[cell % len(body)]
        row = lines[i].split("\t")
        row[cell % len(row)] = value
        lines[i] = "\t".join(row)
    data = ("\n".join(lines) + "\n").encode()
    return data[: max(len(data) - cut, 0)] + junk


def _fit_outcome(files, argv, variant):
    """Exit 0 and strict JSON (no NaN) of ``variant``, or exit 2, one line, no file."""
    import json as _json

    out = files / "fz.json"
    out.unlink(missing_ok=True)
    rc, err = _run([*argv, "-o", str(out)])
    if rc == 0:

        def no_constant(c):
            raise AssertionError(f"{c} in the JSON")

        rec = _json.loads(out.read_text(), parse_constant=no_constant)
        assert rec["variant"] == variant
    else:
        assert rc == 2 and len(err) == 1 and err[0].startswith("headsway fit: error:"), err
        assert not out.exists()
    return rc


@_fuzz(30)
@given(
    key=st.sampled_from([None, "amplitude_deg", "fs_hz", "onset_s"]),
    value=_NUM.map(str),
    cut=st.sampled_from([0, 1, 7, 40, 5000, 200000, 10**7]),
    junk=st.sampled_from([b"", b"\x00\xff\xfe", b"1\t2\n", "é\t\n".encode("latin-1")]),
    cell=st.one_of(st.none(), st.integers(0, 10**6)),
)
def test_fuzz_fit_of_a_damaged_table_gives_valid_json_or_one_line(files, key, value, cut, junk,
                                                                  cell):  # fmt: skip
    """#14: an angles table damaged (a header value, a cell, cut short, bytes appended)."""
    trial = files / "fz.tsv"
    trial.write_bytes(_damaged_table((files / "a.tsv").read_text(), key, value, cut, junk, cell))
    _fit_outcome(files, ["fit", "--trial", str(trial), "--starts", "1"], "ii")


@_fuzz(30)
@given(
    starts=st.one_of(st.none(), st.integers(-3, 3).map(str), _NUM.map(str)),
    seed=st.one_of(st.none(), st.integers(-2, 2**40).map(str), _NUM.map(str)),
    variant=st.sampled_from(["i", "ii", "ii_ht", "nosuch", ""]),
    states=st.one_of(st.none(), st.sampled_from(["80", "242", "81", "0", "x"])),
)
def test_fuzz_fit_options_give_valid_json_or_one_line(files, starts, seed, variant, states):
    """#14: wild values of every ``headsway fit`` option on a good table."""
    argv = ["fit", "--trial", str(files / "a.tsv"), "--variant", variant]
    if starts is None or (starts.lstrip("-").isdigit() and abs(int(starts)) > 3):
        starts = "1"  # a fit of many starts is slow, not a different outcome
    for opt, v in (("--starts", starts), ("--seed", seed), ("--states", states)):
        if v is not None:
            argv += [opt, v]
    _fit_outcome(files, argv, variant)


_JSON = st.recursive(
    st.one_of(
        st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(), st.text(max_size=8)
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


@_fuzz(60)
@given(
    name=st.sampled_from(["frf", "frf", "frf", "fit", "angles", "nosuch", ""]),
    threads=st.one_of(st.none(), st.integers(-2, 3).map(str), st.just("x")),
    where=st.sampled_from(["stimulus", "frf", "angles_path", "out_dir", "bogus", None]),
    value=_JSON,
    as_word=st.booleans(),
)
def test_fuzz_stage_gives_its_output_or_one_line(files, name, threads, where, value, as_word):
    """#14: ``headsway stage`` with one argument of a good ``frf`` command replaced by any
    JSON value (an unknown one added; the output into a folder that does not exist yet),
    for any stage name and thread count.  Every outcome: exit 0 and a readable FRF table, or
    exit 2 with one last line naming the stage, and no output file; never a traceback.
    (Only the input path takes arbitrary text: an output path is where a file goes.)"""
    import json as _json
    import shutil

    from headsway.formats.frf_table import read_frf_table

    out = files / "fz_frf.tsv"
    out.unlink(missing_ok=True)
    shutil.rmtree(files / "nodir", ignore_errors=True)
    args = {"stimulus": _plain()["stimulus"], "frf": _plain()["frf"]}
    paths = {"angles_path": str(files / "a.tsv"), "out_frf": str(out)}
    if where in args:
        args[where] = value
    elif where == "angles_path":
        paths[where] = value if isinstance(value, str) else _json.dumps(value)
    elif where == "out_dir":  # a folder that does not exist yet is made, as Snakemake would
        out = files / "nodir" / "o.tsv"
        paths["out_frf"] = str(out)
    elif where == "bogus":
        args["bogus"] = value
    try:
        text = _json.dumps(args)
    except ValueError:
        text = "{"
    argv = ["stage", name] + (["--threads", threads] if threads is not None else [])
    if as_word:
        argv += [text, *(f"{k}={v}" for k, v in paths.items())]
    else:
        argv += [_json.dumps({**args, **paths}, default=str)]
    rc, err = _run(argv)
    assert not any("Traceback" in ln for ln in err), err
    if rc == 0:
        assert name == "frf"
        _, tables = read_frf_table(out)
        assert set(tables) >= {"legs", "trunk", "head"}
    else:
        assert rc == 2 and err[-1].startswith(f"headsway stage {name}"), err
        assert not out.exists()
