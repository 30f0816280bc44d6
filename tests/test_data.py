"""The data stage: generator -> raw file -> ingestion -> angles -> FRF, against the truth."""

import gzip
import math
from dataclasses import replace

import numpy as np
import pytest

from headsway.data.angles import angles_file, trial_angles
from headsway.data.ingest import DataError, IngestSettings, QualityError, ingest, ingest_file
from headsway.data.raw import RawFormat, read_raw_trial, write_raw_trial
from headsway.experiment.frf import frf
from headsway.experiment.stimulus import lab_stimulus
from headsway.formats.angles_table import read_angles_table
from headsway.formats.sheets import read_sample_sheet
from headsway.twin.cohort import generate_cohort, synthetic_raw_trial
from headsway.twin.spec import CohortSpec

# the data stage against exact geometry: the clean twin (an ideal platform, light noise)
SPEC = CohortSpec(n_subjects=4, seed=11).as_clean()
REALISTIC = CohortSpec(n_subjects=4, seed=11)
SEGMENTS = ("legs", "trunk", "head")


def _write(tmp_path, rt, name="t.tsv.gz"):
    p = tmp_path / name
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.meta, rt.command_deg)
    return p


def _pipeline(path, amp):
    uni, q = ingest(read_raw_trial(path))
    return uni, q, trial_angles(uni, lab_stimulus(), amp)


def _frfs(rt, uni, res):
    """FRFs of the reconstructed and the true angles, on the same grid and windows."""
    st = lab_stimulus(rt.truth["amplitude_deg"])
    g0 = round(uni.t_s[0] * rt.fs_hz)
    n = uni.t_s.size
    stim = res.columns["stimulus_deg"]
    onset = res.meta["onset_s"] - uni.t_s[0]
    out = {}
    for seg in SEGMENTS:
        f_rec = frf(stim, res.columns[f"{seg}_deg"], rt.fs_hz, st, onset_s=onset)
        f_true = frf(stim, rt.true_angles[seg][g0 : g0 + n], rt.fs_hz, st, onset_s=onset)
        out[seg] = (f_rec, f_true)
    return out


@pytest.mark.parametrize("vision,amp", [("EC", 1.0), ("EO", 0.5)])
def test_noiseless_round_trip_is_exact(tmp_path, vision, amp):
    """Marker noise, jitter and dropouts off: the geometry never biases an angle."""
    rt = synthetic_raw_trial(SPEC, 1, vision, amp, noise=False)
    uni, _, res = _pipeline(_write(tmp_path, rt), amp)
    for seg, (f_rec, f_true) in _frfs(rt, uni, res).items():
        rel = np.abs(f_rec.H - f_true.H) / np.abs(f_true.H)
        assert rel.max() < 1e-4, seg
    assert abs(res.meta["onset_s"] - rt.truth["onset_s"]) < 1e-5


@pytest.mark.parametrize("subject", [0, 1, 2, 3])
def test_round_trip_with_realistic_noise(tmp_path, subject):
    """Noise 0.05 mm, jittered time stamps, dropouts: within 2% (gain) and 2 deg (phase)
    of the true angles' FRF at every band with coherence >= 0.5; the platform's onset
    within 1 ms and its lag behind the command reported."""
    vision, amp = SPEC.conditions()[subject]
    rt = synthetic_raw_trial(SPEC, subject, vision, amp)
    uni, q, res = _pipeline(_write(tmp_path, rt), amp)
    for seg, (f_rec, f_true) in _frfs(rt, uni, res).items():
        good = f_true.coherence >= 0.5
        assert good.any(), seg
        gain = np.abs(np.abs(f_rec.H) / np.abs(f_true.H) - 1)[good]
        dph = np.degrees(np.abs(np.angle(f_rec.H / f_true.H)))[good]
        assert gain.max() < 0.02, (seg, gain.max())
        assert dph.max() < 2.0, (seg, dph.max())
    assert abs(res.meta["onset_s"] - rt.truth["onset_s"]) < 1e-3
    assert res.platform_lag_s == pytest.approx(rt.truth["platform_lag_s"], abs=1e-3)
    assert 0.02 < res.platform_lag_s < 0.06
    assert sum(q.filled_gaps.values()) >= 1  # the dropouts were found and filled
    for v in q.marker_noise_mm.values():
        assert v == pytest.approx(SPEC.marker_noise_mm, rel=0.15)


@pytest.mark.parametrize("subject", [0, 1])
def test_the_realistic_platforms_own_dynamics_are_seen_and_aligned(tmp_path, subject):
    """The realistic twin's platform low-passes its command (5 Hz, damping 0.7): the
    ideal PRTS still aligns to its track within 2 ms, and the reported lag behind the
    command is the drawn one within 5 ms; its marker noise is at least 0.1 mm."""
    vision, amp = REALISTIC.conditions()[subject]
    rt = synthetic_raw_trial(REALISTIC, subject, vision, amp)
    _, q, res = _pipeline(_write(tmp_path, rt), amp)
    assert abs(res.meta["onset_s"] - rt.truth["onset_s"]) < 2e-3
    assert res.platform_lag_s == pytest.approx(rt.truth["platform_lag_s"], abs=5e-3)
    ideal = lab_stimulus(amp).as_function(rt.truth["onset_s"])(rt.t_raw_s)
    smooth = np.max(np.abs(rt.platform_deg - ideal))
    assert smooth > 0.01 * amp  # the track is not the ideal profile
    assert REALISTIC.marker_noise_mm >= 0.1
    for v in q.marker_noise_mm.values():
        assert v == pytest.approx(REALISTIC.marker_noise_mm, rel=0.15)


def test_stimulus_is_placed_at_the_sub_sample_onset(tmp_path):
    rt = synthetic_raw_trial(SPEC, 2, "EC", 0.5)
    _, _, res = _pipeline(_write(tmp_path, rt), 0.5)
    onset = res.meta["onset_s"]
    frac = onset * rt.fs_hz - round(onset * rt.fs_hz)
    assert abs(frac) > 0.01  # the true onset is off the grid, and so is the estimate
    ideal = lab_stimulus(0.5).as_function(rt.truth["onset_s"])(res.columns["time_s"])
    assert np.max(np.abs(res.columns["stimulus_deg"] - ideal)) < 1e-3 * 0.5


def test_whole_body_sway_meets_the_realism_targets():
    """docs/conventions.md section 8 on the cohort's average FRFs (averaged in the complex
    domain): eyes-closed gain above eyes-open at the lowest bands, 0.5 deg above 1 deg,
    coherence below 1, phase lag growing with frequency."""
    spec = CohortSpec(n_subjects=6, seed=5)
    avg, coh = {}, {}
    for vis, amp in spec.conditions():
        H, C = [], []
        for s in range(spec.n_subjects):
            rt = synthetic_raw_trial(spec, s, vis, amp, noise=False)
            st = lab_stimulus(amp)
            t = np.arange(rt.true_angles["legs"].size) / rt.fs_hz
            stim = st.as_function(rt.truth["onset_s"])(t)
            r = frf(stim, rt.true_angles["legs"], rt.fs_hz, st, onset_s=rt.truth["onset_s"])
            H.append(r.H)
            C.append(r.coherence)
        avg[(vis, amp)] = np.mean(H, axis=0)
        coh[(vis, amp)] = np.mean(C, axis=0)
    g = {k: np.abs(v) for k, v in avg.items()}
    for amp in (0.5, 1.0):
        assert np.all(g[("EC", amp)][:3] > g[("EO", amp)][:3])
    for vis in ("EC", "EO"):
        assert np.all(g[(vis, 0.5)][:3] > g[(vis, 1.0)][:3])
    assert 0.8 < g[("EC", 1.0)][0] < 1.6  # near 1 with eyes closed
    for k, c in coh.items():
        assert np.all(c < 0.999), k
        ph = np.unwrap(np.angle(avg[k]))
        assert ph[-1] < ph[1] - np.pi / 2  # lag grows with frequency


def test_generated_cohort_files(tmp_path):
    spec = CohortSpec(n_subjects=2, seed=3, differences={"K_PP": 1.5})
    sheet = generate_cohort(spec, tmp_path)
    rows = read_sample_sheet(sheet)
    assert len(rows) == 8 and {r.vision for r in rows} == {"EO", "EC"}
    truth = (tmp_path / "truth.tsv").read_text().splitlines()
    assert truth[0].split("\t")[:6] == ["subject", "vision", "amplitude_deg", "trial", "K_P", "K_D"]
    assert len(truth) == 9
    with gzip.open(rows[0].path, "rt") as f:
        assert f.readline().startswith("# subject: S01")
    # deterministic: a second generation is byte-identical
    again = generate_cohort(spec, tmp_path / "again")
    for r in read_sample_sheet(again):
        assert r.path.read_bytes() == (tmp_path / "raw" / r.path.name).read_bytes()


def test_differences_shift_the_parameter_means():
    from headsway.twin.cohort import draw_parameters

    base = CohortSpec(n_subjects=200, seed=1)
    stiff = CohortSpec(n_subjects=200, seed=1, differences={"K_PP": 2.0, "delay_s": 1.5})
    a = [draw_parameters(base, s, "EC", 1.0, 1).K_PP for s in range(200)]
    b = [draw_parameters(stiff, s, "EC", 1.0, 1).K_PP for s in range(200)]
    assert np.mean(b) / np.mean(a) == pytest.approx(2.0, rel=1e-9)
    # marginal mean and std of the log-normal draws: Table 2's mean (6.9293), and its
    # std (4.6557) as true spread with ``spread: table2``, the twin's by default
    from headsway.twin.cohort import TABLE2
    from headsway.twin.spread import TWIN_SPREAD

    for spread, cv in (
        ("table2", 4.6557 / 6.9293),
        ("calibrated", TWIN_SPREAD[("EC", 1.0)]["K_PP"]),
    ):
        big = CohortSpec(n_subjects=20000, seed=2, spread=spread)
        x = np.array([draw_parameters(big, s, "EC", 1.0, 1).K_PP for s in range(20000)])
        assert np.mean(x) == pytest.approx(6.9293, rel=0.03)
        assert np.std(x) / np.mean(x) == pytest.approx(cv, rel=0.08)
    flat = CohortSpec(n_subjects=3, seed=2, spread="none")
    assert {draw_parameters(flat, s, "EO", 0.5, 1).K_PD for s in range(3)} == {
        TABLE2[("EO", 0.5)]["K_PD"][0]
    }


def test_the_twins_spread_is_table_2s_less_the_estimation_noise():
    """A fitted value as the truth (log-normal, the twin's spread) times an independent
    estimation factor (log-normal, the measured noise alone) has Table 2's coefficient of
    variation wherever the noise leaves room, and the floor holds elsewhere."""
    from headsway.twin.cohort import TABLE2
    from headsway.twin.spread import ESTIMATION_NOISE_CV, SPREAD_FLOOR_CV, TWIN_SPREAD, true_cv

    rng = np.random.default_rng(0)
    z = rng.standard_normal((2, 400_000))
    for c, cells in TABLE2.items():
        for k, (m, sd) in cells.items():
            cv_t, cv_n, cv_p = TWIN_SPREAD[c][k], ESTIMATION_NOISE_CV[c][k], sd / m
            assert cv_t >= SPREAD_FLOOR_CV
            if cv_t > SPREAD_FLOOR_CV:
                s_t, s_n = (math.sqrt(math.log1p(v * v)) for v in (cv_t, cv_n))
                x = np.exp(s_t * z[0] + s_n * z[1])
                assert np.std(x) / np.mean(x) == pytest.approx(cv_p, rel=0.02), (c, k)
            else:
                assert (1 + cv_p**2) / (1 + cv_n**2) - 1 <= SPREAD_FLOOR_CV**2, (c, k)
    assert true_cv(0.5, 0.0) == pytest.approx(0.5) and true_cv(0.3, 0.9) == SPREAD_FLOOR_CV


def test_the_drift_is_1_over_f_of_its_rms_and_adds_to_the_neck_torque():
    from headsway.twin.synthetic import drift_noise

    fs, n = 50.0, 2**15
    x = drift_noise(np.random.default_rng(1), n, fs, 0.05, 0.5)
    assert np.sqrt(np.mean(x * x)) == pytest.approx(0.05, rel=1e-12)
    # the slope of the averaged periodogram in log-log, well below the corner: -1
    f = np.fft.rfftfreq(n, 1 / fs)
    psd = np.zeros(f.size)
    for seed in range(20):
        psd += np.abs(np.fft.rfft(drift_noise(np.random.default_rng(seed), n, fs, 1.0, 0.5))) ** 2
    band = (f > 0.005) & (f < 0.1)
    slope = np.polyfit(np.log(f[band]), np.log(psd[band]), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.1)
    # a twin with drift: the same trial, its head sway moved, the rest unchanged
    spec = CohortSpec(n_subjects=1, seed=3)
    a = synthetic_raw_trial(spec, 0, "EC", 1.0)
    b = synthetic_raw_trial(replace(spec, drift_nm=0.05), 0, "EC", 1.0)
    assert a.truth["K_P"] == b.truth["K_P"]
    np.testing.assert_array_equal(a.true_angles["legs"], b.true_angles["legs"])
    assert np.std(b.true_angles["head"] - a.true_angles["head"]) > 0.01


# ------------------------------------------------------------------ other labs' exports
def test_renamed_columns_metres_and_permuted_axes_read_without_conversion(tmp_path):
    rt = synthetic_raw_trial(SPEC, 0, "EO", 1.0, noise=False)
    ref = _pipeline(_write(tmp_path, rt), 1.0)[2]
    # another lab: y anterior, x right, z up, in metres, its own column names
    fmt = RawFormat(
        rename={f"m{k}_{a}": f"M{k}{a.upper()}" for k in range(1, 10) for a in "xyz"}
        | {"platform_deg": "TILT"},
        units="m",
        axes={"x": "y", "y": "-x", "z": "z"},
    )
    m = rt.markers_mm / 1000.0
    other = np.stack([-m[..., 1], m[..., 0], m[..., 2]], axis=-1)  # file x = -lab y, file y = lab x
    p = tmp_path / "other.tsv"
    cols = ["time_s", "TILT"] + [f"M{k}{a.upper()}" for k in range(1, 10) for a in "xyz"]
    data = np.column_stack([rt.t_raw_s, rt.platform_deg, other.reshape(other.shape[0], -1)])
    p.write_text(
        "\t".join(cols) + "\n" + "".join("\t".join(f"{v:.9f}" for v in row) + "\n" for row in data)
    )
    uni, _ = ingest(read_raw_trial(p, fmt))
    res = trial_angles(uni, lab_stimulus(), 1.0)
    for seg in SEGMENTS:
        # the reference file keeps 0.1 um, about 3e-5 deg on the head
        np.testing.assert_allclose(res.columns[f"{seg}_deg"], ref.columns[f"{seg}_deg"], atol=1e-4)


def test_c3d_files_are_read(tmp_path):
    import ezc3d

    rt = synthetic_raw_trial(SPEC, 0, "EC", 0.5, noise=False)
    n = rt.t_raw_s.size
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"MK{k}" for k in range(1, 10))
    pts = np.ones((4, 9, n))
    pts[:3] = np.transpose(rt.markers_mm, (2, 1, 0))
    c["data"]["points"] = pts
    c["parameters"]["ANALOG"]["RATE"]["value"] = [100]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ("TILT",)
    c["data"]["analogs"] = rt.platform_deg[None, None, :]
    p = tmp_path / "t.c3d"
    c.write(str(p))
    fmt = RawFormat(markers={k: f"MK{k}" for k in range(1, 10)}, c3d_platform="TILT")
    raw = read_raw_trial(p, fmt)
    np.testing.assert_allclose(raw.markers_mm, rt.markers_mm, atol=1e-3)  # float32 storage
    uni, _ = ingest(raw)
    res = trial_angles(uni, lab_stimulus(), 0.5)
    assert abs(res.meta["onset_s"] - rt.truth["onset_s"]) < 1e-3
    with pytest.raises(ValueError, match="marker 3"):
        labels = {k: f"MK{k}" for k in range(1, 10)} | {3: "NOPE"}
        read_raw_trial(p, RawFormat(markers=labels, c3d_platform="TILT"))


# ------------------------------------------------------------------ bad input
@pytest.fixture(scope="module")
def clean_trial():
    return synthetic_raw_trial(SPEC, 3, "EO", 1.0)


def _text(tmp_path, rt):
    p = _write(tmp_path, rt, "t.tsv")
    return p, p.read_text()


def test_truncated_and_unreadable_files(tmp_path, clean_trial):
    p, text = _text(tmp_path, clean_trial)
    p.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"t\.tsv:\d+: .*truncated"):
        read_raw_trial(p)
    gz = _write(tmp_path, clean_trial, "g.tsv.gz")
    gz.write_bytes(gz.read_bytes()[:20000])
    with pytest.raises(ValueError, match=r"g\.tsv\.gz: cannot be read"):
        read_raw_trial(gz)
    bad = tmp_path / "b.tsv"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match=r"b\.tsv: cannot be read"):
        read_raw_trial(bad)
    with pytest.raises(FileNotFoundError, match=r"nope\.tsv"):
        read_raw_trial(tmp_path / "nope.tsv")


def test_missing_columns_and_non_increasing_time(tmp_path, clean_trial):
    p, text = _text(tmp_path, clean_trial)
    p.write_text(text.replace("\tm5_y\t", "\tm5_Y\t"))
    with pytest.raises(ValueError, match=r"missing column\(s\) m5_y"):
        read_raw_trial(p)
    lines = text.split("\n")
    hdr = next(i for i, ln in enumerate(lines) if ln.startswith("time_s"))
    lines[hdr + 101], lines[hdr + 102] = lines[hdr + 102], lines[hdr + 101]
    p.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=rf"t\.tsv:{hdr + 103}: time_s does not increase"):
        read_raw_trial(p)


def test_wrong_units_are_named(tmp_path, clean_trial):
    p, text = _text(tmp_path, clean_trial)
    p.write_text(text.replace("# units: mm", "# units: m"))
    with pytest.raises(DataError, match="look like mm, but m are declared"):
        ingest(read_raw_trial(p))
    rt = clean_trial
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm / 1000, rt.meta)
    with pytest.raises(DataError, match="look like m, but mm are declared"):
        ingest(read_raw_trial(p))
    # y and z swapped: no unit makes a leg of it, so the axes are named too
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm[..., [0, 2, 1]], rt.meta)
    with pytest.raises(DataError, match=r"implausible for a leg .*raw_format\.axes"):
        ingest(read_raw_trial(p))


def test_long_gap_is_a_quality_failure_naming_marker_and_time(tmp_path, clean_trial):
    rt = clean_trial
    mk = rt.markers_mm.copy()
    mk[1000:1030, 5, :] = np.nan  # 0.3 s of marker 6
    p = tmp_path / "g.tsv"
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, mk, rt.meta)
    with pytest.raises(QualityError, match=r"marker 6 .* missing from 9\.9\d\d to 10\.3\d\d s"):
        ingest(read_raw_trial(p))
    # the same gap is filled when the limit allows it
    uni, q = ingest(read_raw_trial(p), IngestSettings(max_gap_s=0.5))
    assert q.longest_gap_s["m6"] == pytest.approx(0.31, abs=0.01)
    assert not np.isnan(uni.markers_mm).any()


def test_platform_that_is_not_the_prts_or_has_another_amplitude(tmp_path, clean_trial):
    rt = clean_trial
    p = tmp_path / "t.tsv"
    write_raw_trial(p, rt.t_raw_s, np.sin(rt.t_raw_s), rt.markers_mm, rt.meta)
    uni, _ = ingest(read_raw_trial(p))
    with pytest.raises(QualityError, match="not the configured PRTS"):
        trial_angles(uni, lab_stimulus(), 1.0)
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.meta)
    uni, _ = ingest(read_raw_trial(p))
    with pytest.raises(QualityError, match=r"moves 1 deg .* amplitude_deg = 0.5"):
        trial_angles(uni, lab_stimulus(), 0.5)


def test_stage_functions_leave_no_partial_output(tmp_path, clean_trial):
    rt = clean_trial
    mk = rt.markers_mm.copy()
    mk[2000:2050, 0, :] = np.nan
    p = tmp_path / "t.tsv"
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, mk, rt.meta)
    out, q = tmp_path / "out" / "u.tsv.gz", tmp_path / "out" / "q.json"
    with pytest.raises(QualityError):
        ingest_file(str(p), str(out), str(q))
    assert not out.exists() and not q.exists()
    p = _write(tmp_path, rt, "ok.tsv.gz")
    ingest_file(str(p), str(out), str(q))
    ang = tmp_path / "out" / "a.tsv.gz"
    with pytest.raises(QualityError):
        angles_file(str(out), str(ang), lab_stimulus(), 0.5)
    assert not ang.exists()
    angles_file(str(out), str(ang), lab_stimulus(), 1.0, extra_meta={"cohort": "c1"})
    tab = read_angles_table(ang)
    assert (
        tab.meta["cohort"] == "c1"
        and abs(tab.onset_s() + tab["time_s"][0] - rt.truth["onset_s"]) < 1e-3
    )


def test_sample_sheet_errors(tmp_path):
    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"

    def check(body, match):
        sheet.write_text("subject\tvision\tamplitude_deg\tpath\ttrial\texclude\n" + body)
        with pytest.raises(ValueError, match=match):
            read_sample_sheet(sheet)

    check("S1\tEO\t1\ta.tsv\t1\t\nS1\tEO\t1.0\ta.tsv\t1\t\n", r"trials\.tsv:3: duplicate of row 2")
    check(
        "S1\tEO\t1\tmissing.tsv\t1\t\n", r"trials\.tsv:2: trial file 'missing.tsv' does not exist"
    )
    check("S1\tXX\t1\ta.tsv\t1\t\n", "vision must be EO or EC")
    check("S1\tEO\t-1\ta.tsv\t1\t\n", "amplitude_deg must be positive")
    check("S1\tEO\tone\ta.tsv\t1\t\n", "is not a number")
    check("S1\tEO\t1\ta.tsv\tx\t\n", "trial 'x' is not an integer")
    sheet.write_text("subject\tvision\tpath\nS1\tEO\ta.tsv\n")
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['amplitude_deg'\]"):
        read_sample_sheet(sheet)
    sheet.write_text(
        "subject\tvision\tamplitude_deg\tpath\texclude\n007\tEC\t0.5\ta.tsv\tfell asleep\n"
    )
    (row,) = read_sample_sheet(sheet)
    assert row.subject == "007" and row.trial == 1 and row.exclude == "fell asleep"
    assert row.trial_id == "007_EC_0.5_1"


def test_amplitudes_that_print_alike_are_one_trial_not_two_silently(tmp_path):
    """Hostile input: rows with amplitudes 1 and 1.0000001 (same subject, vision, trial)
    would share a trial id and one would vanish; the sheet is refused, naming both rows."""
    from headsway.formats.sheets import read_sample_sheet

    (tmp_path / "a.tsv").write_text("x")
    sheet = tmp_path / "trials.tsv"
    sheet.write_text(
        "subject\tvision\tamplitude_deg\ttrial\tpath\n"
        "S01\tEO\t1\t1\ta.tsv\n"
        "S01\tEO\t1.0000001\t1\ta.tsv\n"
    )
    with pytest.raises(ValueError, match=r"trials.tsv:3: duplicate of row 2"):
        read_sample_sheet(sheet)


def test_a_file_of_another_trial_is_a_quality_failure(tmp_path):
    """Hostile input: a file whose header says S01/EO listed in the sheet as OTH/EC is
    not silently relabelled: ingestion fails it, naming both."""
    from headsway.data.ingest import QualityError, ingest_file

    rt = synthetic_raw_trial(SPEC, 0, "EO", 1.0)
    raw = _write(tmp_path, rt)
    with pytest.raises(
        QualityError, match=r"header says subject 'S01', its sample-sheet row 'OTH'"
    ):
        ingest_file(
            raw,
            tmp_path / "u.tsv.gz",
            tmp_path / "q.json",
            extra_meta={"subject": "OTH", "vision": "EC"},
        )
    assert not (tmp_path / "u.tsv.gz").exists()


@pytest.mark.parametrize("factor,hint", [(1000.0, "(time in ms?)"), (1e6, ""), (1e-3, "")])
def test_a_time_column_not_in_seconds_stops_with_a_unit_error(tmp_path, clean_trial, factor, hint):
    """ms read as s looked like every marker missing (the trial excluded, and a whole
    cohort could be so); it is a unit error naming the file, which stops the run."""
    from headsway.adapters.plain import call
    from headsway.adapters.stages.ingest import ingest as ingest_stage

    rt = clean_trial
    p = tmp_path / "ms.tsv.gz"
    write_raw_trial(p, rt.t_raw_s * factor, rt.platform_deg, rt.markers_mm, rt.meta)
    with pytest.raises(DataError, match=r"ms\.tsv\.gz: time_s is not in seconds") as e:
        ingest(read_raw_trial(p))
    assert hint in str(e.value)
    # the workflow's stage lets it through (the job fails, naming the file), it writes no
    # exclusion record that would let the cohort go on without the trial
    out = tmp_path / "u.tsv.gz"
    with pytest.raises(DataError, match="not in seconds"):
        call(ingest_stage, str(p), str(out), str(tmp_path / "q.json"), raw_format={},
             ingest={}, meta={})  # fmt: skip
    assert not out.exists()
    # a clean record at its own rates passes
    ingest(read_raw_trial(_write(tmp_path, rt, "ok.tsv.gz")))


@pytest.mark.parametrize("damage", ["duplicated", "collinear"])
def test_degenerate_head_markers_are_a_quality_failure_naming_the_file(
    tmp_path, clean_trial, damage
):
    rt = clean_trial
    mk = rt.markers_mm.copy()
    if damage == "duplicated":
        mk[:, 1, :] = mk[:, 0, :]  # marker 2 recorded as marker 1
    else:
        mk[:, 2, :] = 2 * mk[:, 1, :] - mk[:, 0, :]  # marker 3 on the line of 1 and 2
    p = tmp_path / "head.tsv.gz"
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, mk, rt.meta)
    uni, _ = ingest(read_raw_trial(p))
    with pytest.raises(QualityError, match=r"head\.tsv\.gz: the head markers are .*collinear"):
        trial_angles(uni, lab_stimulus(), 1.0)


@pytest.mark.parametrize(
    "damage,says",
    [
        ("x and z swapped", "not in the vertical order"),
        ("head and chest markers swapped", "not in the vertical order"),
        ("leaning 60 deg", "not an upright stance"),
        ("frozen head markers", "head markers 1-3 do not move"),
        ("hip marker jumps", "hip-to-ankle distance varies"),
    ],
)
def test_implausible_body_geometry_is_a_quality_failure(tmp_path, clean_trial, damage, says):
    """Hostile input (#14 item 4): geometry that no standing person has passed ingestion
    and was fitted (x/z swapped: legs at 88 deg).  Each is a quality failure with its
    reason, so the trial is excluded and listed."""
    rt = clean_trial
    mk = rt.markers_mm.copy()
    if damage == "x and z swapped":
        mk = mk[:, :, [2, 1, 0]]
    elif damage == "head and chest markers swapped":
        mk[:, [0, 1, 2, 3, 4, 5]] = mk[:, [3, 4, 5, 0, 1, 2]]
    elif damage == "leaning 60 deg":  # the whole body rotated about the ankle
        a = np.radians(60.0)
        x, z = mk[..., 0].copy(), mk[..., 2].copy()
        mk[..., 0], mk[..., 2] = np.cos(a) * x + np.sin(a) * z, -np.sin(a) * x + np.cos(a) * z
    elif damage == "frozen head markers":
        mk[:, 0:3] = mk[0:1, 0:3]
    else:  # the hip marker (7) drifts up by 25 cm over the trial (a loose marker)
        mk[:, 6, 2] += np.linspace(0.0, 250.0, mk.shape[0])
    p = tmp_path / "body.tsv.gz"
    write_raw_trial(p, rt.t_raw_s, rt.platform_deg, mk, rt.meta)
    with pytest.raises(QualityError, match=rf"body\.tsv\.gz: .*{says}"):
        ingest(read_raw_trial(p))


@pytest.mark.parametrize("subject,vision,amp", [(0, "EO", 0.5), (1, "EC", 1.0), (2, "EO", 1.0)])
def test_a_flipped_or_swapped_horizontal_axis_is_a_quality_failure(tmp_path, subject, vision,
                                                                   amp):  # fmt: skip
    """Hostile input (#14 item 4): the anterior axis reversed, or x and y swapped, keeps
    every height, length and lean, and was fitted (x/y: K_P 3.2 against 8.3).  The legs'
    answer to the tilt at the lowest frequencies (forward, in phase: docs/conventions.md
    section 1) tells; realistic-twin trials, the clean file passes."""
    rt = synthetic_raw_trial(REALISTIC, subject, vision, amp)
    for damage, says in [
        (None, None),
        ("x flipped", "the legs sway against the platform's tilt"),
        ("x and y swapped", "the x and y axes look swapped"),
        ("x and y swapped, y flipped", "the x and y axes look swapped"),
    ]:
        mk = rt.markers_mm.copy()
        if damage == "x flipped":
            mk[..., 0] *= -1
        elif damage is not None:
            mk = mk[..., [1, 0, 2]]
            if damage.endswith("y flipped"):
                mk[..., 1] *= -1
        p = tmp_path / "axes.tsv.gz"
        write_raw_trial(p, rt.t_raw_s, rt.platform_deg, mk, rt.meta)
        uni, _ = ingest(read_raw_trial(p))  # every geometric check passes
        if says is None:
            trial_angles(uni, lab_stimulus(), amp)
            continue
        with pytest.raises(QualityError, match=rf"axes\.tsv\.gz: .*{says}.*raw_format\.axes"):
            trial_angles(uni, lab_stimulus(), amp)
        # and a platform recorded with the opposite sign is the same mistake as x flipped
    p = tmp_path / "platform.tsv.gz"
    write_raw_trial(p, rt.t_raw_s, -rt.platform_deg, rt.markers_mm, rt.meta)
    try:
        uni, _ = ingest(read_raw_trial(p))
        trial_angles(uni, lab_stimulus(), amp)
    except QualityError as exc:  # found as not the PRTS, or as reversed: excluded either way
        assert "platform" in str(exc)
    else:
        raise AssertionError("a platform of the opposite sign was accepted")


def test_the_direction_check_on_the_labs_real_trial(comtest):
    """The lab's real COM trial (1 deg, the first cycle discarded as ours are): in the
    lab's own sign convention it answers the tilt in antiphase (the check says reversed);
    mapped onto ours (docs/conventions.md section 1) it passes, at +33 deg.  Without a frontal
    signal the swap test makes no decision."""
    from headsway.data.angles import LOW_HARMONICS, check_sagittal_response
    from headsway.experiment.frf import harmonic_spectra, pooled_frf
    from headsway.experiment.windows import LabWindows, cycle_windows_lab

    st, lab = lab_stimulus(1.0), LabWindows()
    x, y = comtest["stimulus"], comtest["response"]
    s0, r0 = cycle_windows_lab(x.size, y.size, lab, 1)
    X = harmonic_spectra(x, s0, lab.length, st.odd_harmonics())
    Y = harmonic_spectra(y, r0, lab.length, st.odd_harmonics())
    H, r = pooled_frf(X, Y, LOW_HARMONICS)
    assert np.degrees(np.angle(-H)) == pytest.approx(33.0, abs=1.0)
    assert H.real + r < 0 < -H.real - r  # significant either way
    with pytest.raises(QualityError, match="comtest: the legs sway against the platform's tilt"):
        check_sagittal_response("comtest", (H, r), None)
    check_sagittal_response("comtest", (-H, r), None)


def test_pooled_frf_of_a_known_response():
    """A response of exactly 0.7 x the stimulus delayed by a quarter cycle of the first
    harmonic: the pooled FRF of one harmonic is 0.7 exp(-i pi/2), and no noise: r = 0."""
    from headsway.experiment.frf import pooled_frf

    rng = np.random.default_rng(1)
    X = rng.normal(size=(2, 6)) + 1j * rng.normal(size=(2, 6))
    H, r = pooled_frf(X, 0.7 * np.exp(-0.5j * np.pi) * X, 4)
    assert H == pytest.approx(0.7 * np.exp(-0.5j * np.pi)) and r == pytest.approx(0.0, abs=1e-7)
    Hn, rn = pooled_frf(X, rng.normal(size=(2, 6)) + 0j, 4)  # unrelated: a wide disc
    assert rn > abs(Hn)
    with pytest.raises(ValueError, match="n_harmonics"):
        pooled_frf(X, X, 0)


def test_a_byte_order_mark_is_accepted_in_raw_files_and_sheets(tmp_path, clean_trial):
    """Spreadsheets write a UTF-8 byte-order mark; it used to hide the first column."""
    p = _write(tmp_path, clean_trial, "r.tsv")
    b = tmp_path / "bom.tsv"
    b.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    a, c = read_raw_trial(p), read_raw_trial(b)
    np.testing.assert_array_equal(a.markers_mm, c.markers_mm)
    np.testing.assert_array_equal(a.t_s, c.t_s)
    sheet = tmp_path / "trials.tsv"
    sheet.write_bytes(b"\xef\xbb\xbfsubject\tvision\tamplitude_deg\tpath\nS01\tEO\t1\tbom.tsv\n")
    (row,) = read_sample_sheet(sheet)
    assert row.subject == "S01" and row.path.name == "bom.tsv"
