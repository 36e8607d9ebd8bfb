"""The real UR10 recordings (lfdbook.data.ur10_real) and Chapter 5d (lfdbook.chapters.ur10_real)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from lfdbook.data import ur10_real
from lfdbook.paths import REPO_ROOT

HEADER = ("Time,ROS secs,ROS nsecs,________p_x________,________p_y________,________p_z________,"
          "________q_x________,________q_y________,________q_z________,________q_w________,"
          "gripper_position,gripper_force,shoulder_pan_joint,shoulder_lift_joint,elbow_joint,"
          "wrist_1_joint,wrist_2_joint,wrist_3_joint")


def _csv_dir() -> Path | None:
    """The original CSVs, if this checkout has them (a reader's clone does not)."""
    candidates = [os.environ.get("LFDBOOK_UR10_REAL_CSV"),
                  REPO_ROOT.parent / "shared" / "data" / "ur10_real"]
    for c in candidates:
        if c and Path(c).is_dir() and list(Path(c).glob("*.csv")):
            return Path(c)
    return None


@pytest.fixture(scope="module")
def recordings():
    return ur10_real.load_recordings()


def _write_csv(path: Path, rec: ur10_real.Recording, rows=slice(None), header=HEADER) -> Path:
    stamp = 1_734_171_265_000_000_000 + np.round(rec.time[rows] * 1e9).astype(np.int64)
    n = len(stamp)
    table = np.column_stack([np.arange(n) * 16, stamp // 10**9, stamp % 10**9,
                             rec.ee_pose[rows], rec.gripper[rows] * 255, -np.ones(n),
                             rec.joints[rows]])
    lines = [header] + [",".join(repr(float(v)) if j > 2 else str(int(v))
                                 for j, v in enumerate(row)) for row in table]
    path.write_text("\n".join(lines) + "\n")
    return path


# -- the committed file --------------------------------------------------------------------------

def test_the_committed_file_holds_24_recordings(recordings):
    assert ur10_real.DATA_FILE.stat().st_size < 5e6
    assert len(recordings) == 24
    assert [r.name.split("_")[0] for r in recordings] == [str(i) for i in range(24)]
    for r in recordings:
        assert 3000 < len(r) < 4000 and 55 < r.duration < 70
        assert r.columns().shape == (len(r), 7)
        assert np.array_equal(r.column("wrist_3_joint"), r.joints[:, 5])
        assert set(np.unique(r.gripper)) == {0.0, 1.0}
    with pytest.raises(ValueError, match="name must be one of"):
        recordings[0].column("wrist_4_joint")


def test_turning_phase_and_turn_count(recordings):
    counts = []
    for r in recordings:
        a, b = ur10_real.turning_phase(r)
        held = np.ptp(r.joints[a:b, :5], axis=0)
        assert held.max() < 2e-3  # the other joints hold
        assert np.ptp(r.joints[a:b, 5]) > 1.0  # wrist 3 turns
        assert 40 < r.time[b - 1] - r.time[a] < 55
        assert r.gripper[a] == 1.0  # the first twist starts with the gripper closed
        c = ur10_real.turn_count(r, (a, b))
        counts.append(c)
        # each stroke is 2 pi / c: one revolution per recording
        assert c * np.ptp(r.joints[a:b, 5]) == pytest.approx(2 * np.pi, rel=0.02)
    assert {c: counts.count(c) for c in set(counts)} == {3: 6, 4: 6, 5: 5, 6: 7}


def test_turn_count_of_a_synthetic_wave():
    t = np.linspace(0, 30, 3000)
    for c in (1, 3, 6):
        w3 = 0.5 - 0.5 * (1 - np.cos(2 * np.pi * c * t / 30)) + 1e-3 * np.sin(400 * t)
        joints = np.zeros((len(t), 6))
        joints[:, 5] = w3
        pose = np.tile([0, 0, 1, 0, 0, 0, 1.0], (len(t), 1))
        rec = ur10_real.Recording("wave", t, joints, np.ones(len(t)), pose)
        assert ur10_real.turn_count(rec) == c


def test_resample(recordings):
    r = recordings[1]
    a, b = ur10_real.turning_phase(r)
    times, Y = ur10_real.resample(r, 100)
    assert times.shape == (100,) and Y.shape == (100, 7)
    assert times[0] == 0 and times[-1] == pytest.approx(r.time[b - 1] - r.time[a])
    assert np.allclose(Y[0], r.columns()[a]) and np.allclose(Y[-1], r.columns()[b - 1])
    with pytest.raises(ValueError, match="n_steps"):
        ur10_real.resample(r, 1)
    with pytest.raises(ValueError, match="phase"):
        ur10_real.resample(r, 10, phase=(5, 5))
    with pytest.raises(TypeError, match="Recording"):
        ur10_real.resample(r.joints, 10)


# -- malformed input -----------------------------------------------------------------------------

def test_a_good_csv_reads_back(tmp_path, recordings):
    r = recordings[0]
    back = ur10_real.read_csv(_write_csv(tmp_path / "0_x.csv", r, slice(0, 300)))
    assert back.name == "0_x.csv" and len(back) == 300
    assert np.allclose(back.time, r.time[:300], atol=2e-9)
    assert np.array_equal(back.joints, r.joints[:300].astype(np.float32))
    assert np.array_equal(back.gripper, r.gripper[:300])


def test_malformed_csvs_raise_clear_errors(tmp_path, recordings):
    r = recordings[0]
    bad_header = HEADER.replace(",wrist_3_joint", "")
    path = tmp_path / "a.csv"
    path.write_text(bad_header + "\n1,2,3\n")
    with pytest.raises(ValueError, match=r"missing columns \['wrist_3_joint'\]"):
        ur10_real.read_csv(path)
    short = _write_csv(tmp_path / "short.csv", r, slice(0, 10))
    with pytest.raises(ValueError, match="too short, 10 samples"):
        ur10_real.read_csv(short)
    good = _write_csv(tmp_path / "good.csv", r, slice(0, 100))
    lines = good.read_text().splitlines()
    lines[5], lines[6] = lines[6], lines[5]  # two time stamps out of order
    (tmp_path / "order.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="time must increase strictly"):
        ur10_real.read_csv(tmp_path / "order.csv")
    lines = good.read_text().splitlines()
    cells = lines[7].split(",")
    cells[-1] = "nan"
    lines[7] = ",".join(cells)
    (tmp_path / "nan.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="joints contains NaN"):
        ur10_real.read_csv(tmp_path / "nan.csv")
    lines = good.read_text().splitlines()
    lines[8] = lines[8] + ",1.0"
    (tmp_path / "ragged.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="unreadable values|values a row"):
        ur10_real.read_csv(tmp_path / "ragged.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match="empty file"):
        ur10_real.read_csv(tmp_path / "empty.csv")
    with pytest.raises(FileNotFoundError):
        ur10_real.read_csv(tmp_path / "none.csv")


def test_malformed_recordings_and_files(tmp_path, recordings):
    r = recordings[0]
    n = 100
    args = dict(name="x", time=r.time[:n], joints=r.joints[:n], gripper=r.gripper[:n],
                ee_pose=r.ee_pose[:n])
    with pytest.raises(ValueError, match="joints must have shape"):
        ur10_real.Recording(**{**args, "joints": r.joints[:n, :5]})
    with pytest.raises(ValueError, match="gripper has 99 samples"):
        ur10_real.Recording(**{**args, "gripper": r.gripper[:n - 1]})
    with pytest.raises(ValueError, match=r"gripper must lie in \[0, 1\]"):
        ur10_real.Recording(**{**args, "gripper": np.full(n, 255.0)})
    with pytest.raises(ValueError, match="unit norm"):
        ur10_real.Recording(**{**args, "ee_pose": r.ee_pose[:n] * [1, 1, 1, 2, 2, 2, 2]})
    moving = np.cumsum(np.full((n, 6), 0.01), axis=0)
    with pytest.raises(ValueError, match="never hold still"):
        ur10_real.turning_phase(ur10_real.Recording(**{**args, "joints": moving}))
    still = np.zeros((n, 6))
    with pytest.raises(ValueError, match="wrist 3 does not move"):
        ur10_real.turning_phase(ur10_real.Recording(**{**args, "joints": still}))
    with np.load(ur10_real.DATA_FILE) as f:
        arrays = {k: f[k] for k in f.files}
    np.savez(tmp_path / "missing.npz", **{k: v for k, v in arrays.items() if k != "ee_pose"})
    with pytest.raises(ValueError, match=r"missing arrays \['ee_pose'\]"):
        ur10_real.load_recordings(tmp_path / "missing.npz")
    np.savez(tmp_path / "offsets.npz", **{**arrays, "offsets": arrays["offsets"][:-1]})
    with pytest.raises(ValueError, match="offsets"):
        ur10_real.load_recordings(tmp_path / "offsets.npz")
    with pytest.raises(FileNotFoundError, match="rebuild it"):
        ur10_real.load_recordings(tmp_path / "none.npz")


# -- the derivation --------------------------------------------------------------------------------

def test_the_derivation_reproduces_the_committed_file(tmp_path):
    csv_dir = _csv_dir()
    if csv_dir is None:
        pytest.skip("the original CSVs are not in this checkout (set LFDBOOK_UR10_REAL_CSV)")
    rebuilt = dict(np.load(ur10_real.derive(csv_dir, tmp_path / "x.npz")))
    with np.load(ur10_real.DATA_FILE) as f:
        committed = {k: f[k] for k in f.files}
    assert rebuilt.keys() == committed.keys()
    for k, v in committed.items():
        assert rebuilt[k].dtype == v.dtype and np.array_equal(rebuilt[k], v), k


def test_the_derivation_script_on_two_csvs(tmp_path, recordings, capsys):
    src = tmp_path / "csv"
    src.mkdir()
    for i in (1, 0):
        _write_csv(src / f"{i}_2024.csv", recordings[i], slice(0, 200 + i))
    assert ur10_real.main([str(src), str(tmp_path / "out.npz")]) == 0
    assert "2 recordings, 401 samples" in capsys.readouterr().out
    back = ur10_real.load_recordings(tmp_path / "out.npz")
    assert [r.name for r in back] == ["0_2024.csv", "1_2024.csv"]
    assert np.array_equal(back[1].joints, recordings[1].joints[:201])
    assert ur10_real.main([]) == 2
    with pytest.raises(FileNotFoundError, match="no CSV files"):
        ur10_real.derive(tmp_path / "out.npz.d")


# -- Chapter 5d ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def data(recordings):
    from lfdbook.chapters import ur10_real as ur

    return ur.real_dataset(60, split_seed=1, recordings=recordings)


def test_real_dataset_split_is_stratified(data, recordings):
    from lfdbook.chapters import ur10_real as ur

    assert data.demos.Y.shape == (24, 60, 7) and data.test.n_demos == 8
    labels = data.demos.labels
    assert sorted(labels[data.test_idx]) == [3, 3, 4, 4, 5, 5, 6, 6]
    assert np.allclose(data.demos.context[:, 0], labels / 6)
    assert abs(data.train.Y[..., 5].mean()) < 1e-9  # normalised on the training part
    assert data.duration_for(3) == pytest.approx(45.3, abs=0.2)
    again = ur.real_dataset(60, split_seed=1, recordings=recordings)
    assert np.array_equal(again.test_idx, data.test_idx)
    other = ur.real_dataset(60, split_seed=2, recordings=recordings)
    assert not np.array_equal(other.test_idx, data.test_idx)
    with pytest.raises(ValueError, match="too few to hold out"):
        ur.real_dataset(60, recordings=recordings, test_per_count=5)
    with pytest.raises(ValueError, match="recordings is empty"):
        ur.real_dataset(60, recordings=[])
    with pytest.raises(ValueError, match="no training recording has 2 twists"):
        data.duration_for(2)


def test_networks_promp_and_errors(data):
    from lfdbook.chapters import common
    from lfdbook.chapters import ur10_real as ur

    grid = common.train_periodic_grid(data.train, ("CNMP", "PEMP"), [0, 1], n_iters=6,
                                      size="small", snapshot=ur.snapshot_fn(data, [0, 7]),
                                      snapshot_every=3, batch_size=4, n_max=5, m_max=10)
    assert sorted(grid) == [(0, "CNMP"), (0, "PEMP"), (1, "CNMP"), (1, "PEMP")]
    run = grid[(0, "PEMP")]
    assert sorted(run["snapshots"]) == [3, 6] and run["snapshots"][6].shape == (2, 60, 7)
    pred = ur.network_predictions(run["model"], data)
    assert pred.shape == (8, 60, 7)
    assert np.allclose(pred[[0, 7]], run["snapshots"][6], atol=1e-5)
    err = ur.heldout_errors(pred, data)
    assert err["wrist3"].shape == err["joints"].shape == (8,)
    promp_pred = ur.promp_predictions(ur.fit_promp(data, 20), data)
    perfect = ur.heldout_errors(data.test.Y, data)
    assert np.all(perfect["wrist3"] == 0)
    flat = data.test.Y[..., 5].var(axis=1)
    assert ur.heldout_errors(promp_pred, data)["wrist3"].mean() < 0.1 * flat.mean()
    per_seed = {k: [ur.heldout_errors(grid[(s, k)]["pred"] if "pred" in grid[(s, k)] else
                                      ur.network_predictions(grid[(s, k)]["model"], data),
                                      data)["wrist3"] for s in (0, 1)] for k in ("CNMP", "PEMP")}
    test = common.compare_over_seeds(per_seed)
    assert test["welch_p"] is not None and 0 <= test["wilcoxon_p"] <= 1
    assert len(test["per_seed"]["PEMP"]) == 2
    with pytest.raises(ValueError, match="pred must have shape"):
        ur.heldout_errors(pred[:, :10], data)
    with pytest.raises(TypeError, match="RealDataset"):
        ur.network_predictions(run["model"], data.demos)
    with pytest.raises(ValueError, match="per-test errors of 'ProMP'"):
        common.compare_over_seeds(per_seed, "PEMP", "ProMP")


def test_fk_agrees_with_the_recorded_poses(recordings):
    from lfdbook.chapters import ur10_real as ur

    check = ur.fk_check(recordings[:1])
    s = check["summary"]
    assert s["pos_mm_still"]["max"] < 1.0 and s["rot_deg_still"]["max"] < 0.1
    assert s["pos_mm_all"]["max"] < 10.0 and s["rot_deg_all"]["max"] < 1.0
    assert check["pos_mm"].shape == check["moving"].shape == (len(recordings[0]),)
    with pytest.raises(TypeError, match="Recording"):
        ur.fk_check([recordings[0].joints])
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        ur.forward_kinematics(np.zeros((3, 5)))


def test_replay_turns_the_simulated_cap(data):
    from lfdbook.chapters import ur10_real as ur
    from lfdbook.sim import ur10

    wave = np.zeros((21, 7))
    wave[:, 5] = np.r_[np.linspace(0, -1, 11), np.linspace(-0.9, 0, 10)]
    wave[:11, 6] = 1.0  # closed on the way down, open on the way back
    assert ur.closed_travel(wave) == pytest.approx(1.0)
    Y = data.demos.Y[int(data.test_idx[0])]
    Y = Y[:int(np.argmax(Y[:, 6] < 0.5))]  # the first stroke, gripper closed
    targets = ur.sim_targets(Y)
    assert np.allclose(targets[:, :5], ur10.Q_GRASP[:5])
    assert np.array_equal(targets[:, 5], Y[:, 5])
    out = ur.replay(Y, 5.0)
    assert out["travel"] > 0.5 and out["turn"] == pytest.approx(out["travel"], rel=0.1)
    with pytest.raises(ValueError, match="shape"):
        ur.sim_targets(Y[:, :6])


def test_figures(data, recordings):
    import matplotlib.pyplot as plt

    from lfdbook.chapters import ur10_real as ur

    ax = ur.figure_5_8(recordings, data)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [f"c = {c}" for c in (3, 4, 5, 6)]
    snaps = {3: data.test.Y[[0, 7]], 6: data.test.Y[[0, 7]]}
    fig = ur.figure_5_9({"PEMP": {"snapshots": snaps}}, data, [0, 7], [3, 6])
    assert len(fig.axes) == 4
    fig = ur.figure_fk(ur.fk_check(recordings[:1]))
    assert len(fig.axes) == 2
    plt.close("all")
