"""The labelled-marker exports (headsway.data.labelled): one trial written as a Vicon Nexus
CSV, a Qualisys TSV and a C3D file (each in its documented layout, at 200 Hz, with other
labels, units and extra points) gives the angles table of the same trial's format-v1 file;
the platform's tilt from markers on it and from an analog channel."""

from __future__ import annotations

import re

import numpy as np
import pytest

from headsway.data.angles import trial_angles
from headsway.data.ingest import ingest
from headsway.data.labelled import platform_from_markers, resample_analog
from headsway.data.raw import MARKERS, RawFormat, raw_kind, read_raw_trial, write_raw_trial
from headsway.experiment.stimulus import lab_stimulus
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec

FS = 200.0  # not the default 100 Hz
AMP = 1.0
#: the file's own labels for the nine roles, and what else a lab's model puts in a file
LABELS = {1: "LFHD", 2: "RFHD", 3: "LBHD", 4: "CLAV", 5: "LSHO", 6: "RSHO", 7: "LASI",
          8: "LKNE", 9: "LKNM"}  # fmt: skip
PLATFORM = ("PLAT_FRONT", "PLAT_BACK")
EXTRA = ("C7", "T10", "STRN", "CentreOfMass")
FMT = RawFormat(markers=LABELS, platform_markers=PLATFORM)
#: the platform markers' positions at rest (mm; the lab frame's origin is on its axis)
AT_REST = np.array([[320.0, 0.0, 40.0], [-280.0, 0.0, 55.0]])


def tilt_points(tilt_deg: np.ndarray) -> np.ndarray:
    """The platform markers turned by the tilt (positive: the front edge down)."""
    a = np.radians(tilt_deg)[:, None]
    x, z = AT_REST[:, 0][None], AT_REST[:, 2][None]
    xs = x * np.cos(a) + z * np.sin(a)
    zs = -x * np.sin(a) + z * np.cos(a)
    return np.stack([xs, np.zeros_like(xs), zs], axis=-1)


def _on_grid(t, t_raw, markers_mm, platform_deg):
    """Markers and platform interpolated onto the times ``t`` (gaps bridged)."""
    mk = np.empty((t.size, *markers_mm.shape[1:]))
    for i in range(markers_mm.shape[1]):
        for a in range(3):
            ok = np.isfinite(markers_mm[:, i, a])
            mk[:, i, a] = np.interp(t, t_raw[ok], markers_mm[ok, i, a])
    ok = np.isfinite(platform_deg)
    return mk, np.interp(t, t_raw[ok], platform_deg[ok])


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    """A trial on a 200 Hz grid, at the precision format v1 keeps, with a few gaps."""
    rt = synthetic_raw_trial(CohortSpec(n_subjects=1, seed=21), 0, "EC", AMP)
    t = np.arange(int(rt.t_raw_s[-1] * FS)) / FS
    mk, tilt = _on_grid(t, rt.t_raw_s, rt.markers_mm, rt.platform_deg)
    tilt = np.round(tilt, 5)
    tilt[t < 0.5] = 0.0  # at rest before the stimulus (its onset is past 1 s)
    mk = np.round(mk, 4)
    mk[3000:3005, 1] = np.nan  # a gap of 25 ms in marker 2
    mk[5000:5002, 7] = np.nan
    d = tmp_path_factory.mktemp("labelled")
    v1 = d / "v1.tsv"
    write_raw_trial(v1, t, tilt, mk, {"subject": "S01", "vision": "EC", "amplitude_deg": AMP})
    return {"dir": d, "t": t, "markers": mk, "tilt": tilt, "v1": v1, "ref": _angles(v1)}


def _angles(path, fmt=RawFormat()):  # noqa: B008 (frozen)
    uni, _ = ingest(read_raw_trial(path, fmt))
    return trial_angles(uni, lab_stimulus(), AMP)


def _points(trial) -> tuple[list[str], np.ndarray]:
    """15 labelled points per frame: the nine roles (shuffled among the others), the
    platform's two and four more."""
    n = trial["t"].size
    extra = 1000.0 + np.arange(4 * 3, dtype=float).reshape(1, 4, 3) + np.zeros((n, 4, 3))
    names = [*EXTRA[:2], *(LABELS[k] for k in (5, 1, 9, 3, 7, 2, 8, 4, 6)), *PLATFORM, *EXTRA[2:]]
    body = trial["markers"][:, [k - 1 for k in (5, 1, 9, 3, 7, 2, 8, 4, 6)]]
    pts = np.concatenate([extra[:, :2], body, tilt_points(trial["tilt"]), extra[:, 2:]], axis=1)
    return names, pts


def _same_angles(res, ref, atol):
    """The angles table of the v1 file, to the precision of the file's numbers; the
    platform column from markers to theirs (0.1 um over the markers' 600 mm: 2e-5 deg)."""
    assert abs(res.meta["onset_s"] - ref.meta["onset_s"]) < max(atol, 1e-6)
    for col in ("stimulus_deg", "legs_deg", "trunk_deg", "head_deg"):
        np.testing.assert_allclose(res.columns[col], ref.columns[col], atol=atol, rtol=0)
    np.testing.assert_allclose(
        res.columns["platform_deg"], ref.columns["platform_deg"], atol=max(atol, 2e-5), rtol=0
    )


def write_vicon_csv(path, names, pts_mm, fs, unit="mm"):
    """Nexus's layout: a Devices block first (skipped), then the Trajectories block."""
    scale = 1000.0 if unit == "m" else 1.0
    lines = ["Devices", "1000", ",,Force Plate 1 - Force,,", "Frame,Sub Frame,Fx,Fy,Fz",
             ",,N,N,N", "1,0,0,0,0", "", "Trajectories", f"{fs:g}",
             ",," + ",".join(f"Sub01:{m},," for m in names).rstrip(","),
             "Frame,Sub Frame," + ",".join("X,Y,Z" for _ in names),
             ",," + ",".join(f"{unit},{unit},{unit}" for _ in names)]  # fmt: skip
    for k, row in enumerate(pts_mm / scale):
        cells = ["" if np.isnan(v) else f"{v:.7f}" for v in row.ravel()]
        lines.append(f"{k + 1},0," + ",".join(cells))
    lines += ["", "Model Outputs", "200", ",,Sub01:LKneeAngles,,", "Frame,Sub Frame,X,Y,Z"]
    path.write_text("\n".join(lines) + "\n")


def write_qualisys_tsv(path, names, pts_mm, fs):
    """QTM's 3D TSV layout, a missing sample as 0.000 0.000 0.000."""
    n = len(pts_mm)
    head = [f"NO_OF_FRAMES\t{n}", "NO_OF_CAMERAS\t8", f"NO_OF_MARKERS\t{len(names)}",
            f"FREQUENCY\t{fs:g}", "NO_OF_ANALOG\t0", "ANALOG_FREQUENCY\t0", "DESCRIPTION\t--",
            "TIME_STAMP\t2026-12-18, 09:00:00.000\t1234.5", "DATA_INCLUDED\t3D",
            "MARKER_NAMES\t" + "\t".join(names),
            "TRAJECTORY_TYPES\t" + "\t".join("Measured" for _ in names),
            "Frame\tTime\t" + "\t".join(f"{m} {a}" for m in names for a in "XYZ")]  # fmt: skip
    body = []
    for k, row in enumerate(np.where(np.isnan(pts_mm), 0.0, pts_mm)):
        body.append(f"{k + 1}\t{k / fs:.5f}\t" + "\t".join(f"{v:.4f}" for v in row.ravel()))
    path.write_text("\n".join(head + body) + "\n")


def write_c3d(path, names, pts_mm, fs, unit="mm", analog=None, analog_fs=None):
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [fs]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c["parameters"]["POINT"]["UNITS"]["value"] = [unit]
    p = np.ones((4, len(names), len(pts_mm)))
    p[:3] = np.transpose(pts_mm / (1000.0 if unit == "m" else 1.0), (2, 1, 0))
    p[:, np.isnan(p[:3]).any(axis=0)] = np.nan
    c["data"]["points"] = p
    if analog is not None:
        c["parameters"]["ANALOG"]["RATE"]["value"] = [analog_fs]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = ("TILT",)
        c["data"]["analogs"] = analog[None, None, :]
    c.write(str(path))


def test_a_vicon_csv_gives_the_v1_files_angles(trial):
    names, pts = _points(trial)
    p = trial["dir"] / "trial.csv"
    write_vicon_csv(p, names, pts, FS, unit="m")
    assert raw_kind(p) == "vicon"
    raw = read_raw_trial(p, FMT)
    np.testing.assert_allclose(raw.t_s, trial["t"], atol=1e-12)
    np.testing.assert_allclose(raw.markers_mm, trial["markers"], atol=1e-9)
    _same_angles(_angles(p, FMT), trial["ref"], atol=1e-6)


def test_a_qualisys_tsv_gives_the_v1_files_angles(trial):
    names, pts = _points(trial)
    p = trial["dir"] / "trial_qtm.tsv"
    write_qualisys_tsv(p, names, pts, FS)
    assert raw_kind(p) == "qualisys"
    raw = read_raw_trial(p, FMT)
    assert np.isnan(raw.markers_mm[3000:3005, 1]).all()  # QTM's 0 0 0: missing
    np.testing.assert_allclose(raw.markers_mm, trial["markers"], atol=1e-9)
    _same_angles(_angles(p, FMT), trial["ref"], atol=1e-6)


def test_a_c3d_with_15_points_and_a_tracked_platform_gives_the_v1_files_angles(trial):
    names, pts = _points(trial)
    assert len(names) == 15
    p = trial["dir"] / "trial.c3d"
    write_c3d(p, names, pts, FS, unit="m")
    raw = read_raw_trial(p, FMT)
    np.testing.assert_allclose(raw.markers_mm, trial["markers"], atol=2e-3)  # float32
    np.testing.assert_allclose(raw.platform_deg, trial["tilt"], atol=1e-5)
    _same_angles(_angles(p, FMT), trial["ref"], atol=2e-4)


def test_the_platform_tilt_from_its_markers_has_the_projects_sign():
    tilt = np.array([0.0, 1.0, -0.5, 2.0])
    pts = tilt_points(tilt)
    t = np.arange(4) * 0.5  # the first frame alone is at rest
    np.testing.assert_allclose(platform_from_markers(pts, t), tilt, atol=1e-12)
    assert pts[1, 0, 2] < pts[0, 0, 2]  # positive: the front edge down (toes down)
    three = np.concatenate([pts, tilt_points(tilt)[:, :1] * 0.5], axis=1)  # a third marker
    np.testing.assert_allclose(platform_from_markers(three, t), tilt, atol=1e-12)
    gone = pts.copy()
    gone[2, 1] = np.nan
    assert np.isnan(platform_from_markers(gone, t)[2])


def test_an_analog_tilt_is_filtered_before_it_is_sampled(trial):
    """A 400 Hz component of a 1 kHz channel folds onto 0 Hz in every 10th sample (a
    decimation's offset of its full amplitude); the reader's low-pass removes it."""
    t = trial["t"][:4000]
    per = 10
    ta = np.arange(t.size * per) / (FS * per)
    clean = np.interp(ta, t, trial["tilt"][:4000])
    noisy = clean + 0.3 * np.cos(2 * np.pi * 400.0 * ta)
    decimated = noisy[::per]
    assert np.max(np.abs(decimated - trial["tilt"][:4000])) > 0.29
    got = resample_analog(noisy, per, t.size)
    assert np.max(np.abs(got[50:-50] - trial["tilt"][50:3950])) < 2e-3
    names, pts = _points(trial)
    p = trial["dir"] / "analog.c3d"
    write_c3d(p, names[:11] + names[13:], np.delete(pts[:4000], [11, 12], axis=1), FS,
              analog=noisy, analog_fs=FS * per)  # fmt: skip
    raw = read_raw_trial(p, RawFormat(markers=LABELS, c3d_platform="TILT"))
    assert np.max(np.abs(raw.platform_deg[50:-50] - trial["tilt"][50:3950])) < 2e-3


@pytest.mark.parametrize(
    ("fmt", "says"),
    [
        (RawFormat(markers=LABELS | {3: "NOPE"}, platform_markers=PLATFORM),
         "marker 3 (label 'NOPE') not among the file's labels"),
        (RawFormat(markers=LABELS), "no platform tilt: name two or more markers"),
        (RawFormat(platform_markers=PLATFORM), "marker 1 (label 'm1') not among"),
    ],
)  # fmt: skip
def test_a_labelled_file_that_does_not_fit_the_format_is_named(trial, tmp_path, fmt, says):
    names, pts = _points(trial)
    p = tmp_path / "t.csv"
    write_vicon_csv(p, names, pts[:400], FS)
    with pytest.raises(ValueError, match=re.escape(says)) as e:
        read_raw_trial(p, fmt)
    assert str(p) in str(e.value) and ("raw_format" in str(e.value))
    assert list(MARKERS) == list(range(1, 10))


def write_as(kind: str, raw_path, out_path, fs: float = FS) -> None:
    """A format-v1 trial as a labelled export (``vicon``, ``qualisys`` or ``c3d``) at
    ``fs`` on a regular grid, its platform as two tracked markers (:data:`FMT`)."""
    rt = read_raw_trial(raw_path)
    t = np.arange(int((rt.t_s[-1] - rt.t_s[0]) * fs)) / fs + rt.t_s[0]
    mk, tilt = _on_grid(t, rt.t_s, rt.markers_mm, rt.platform_deg)
    names, pts = _points({"t": t, "markers": mk, "tilt": tilt})
    {"vicon": write_vicon_csv, "qualisys": write_qualisys_tsv, "c3d": write_c3d}[kind](
        out_path, names, pts, fs
    )
