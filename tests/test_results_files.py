"""Results files stay small and fast to use: the arrays are deflated with every bound kept bit for bit and
plain `numpy.load` reads them; files of the previous version (stored, not deflated) load as before; a
checkpoint is deflated too and resumes; the tolerance test of `sample` finds the boxes near each design
by an index and keeps exactly the designs the previous all-pairs test kept."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from kernel import sample as sampling
from kernel.files import write_results
from kernel.paving import _savez, read_npz, write_npz
from kernel.session import Options, solve


@pytest.fixture(scope="module")
def outcome(wrist):
    """The wrist on its check points at 1.5 times the paper's epsilon (contracted: boxes with cells; 14,872
    feasible, 2,312 infeasible with witnesses)."""
    return solve(wrist, Options(poses="points", eps_scale=1.5))


@pytest.fixture(scope="module")
def written(outcome, tmp_path_factory):
    path = tmp_path_factory.mktemp("results") / "wrist.npz"
    write_results(outcome, path)
    return path


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()  # (NaN witnesses too)


def test_every_bound_is_kept_bit_for_bit_and_plain_numpy_reads_it(outcome, written):
    expected = outcome.solver.paving.arrays()
    assert expected["feasible_lo"].shape[0] > 1000 and "infeasible_witness_lo" in expected
    with np.load(written, allow_pickle=False) as r:  # plain numpy, the keys as before
        plain = {k: r[k] for k in r.files}
    arrays, meta = read_npz(written, "results file")
    assert meta["kind"] == "ivdesign results" and json.loads(str(plain["meta"])) == meta
    for key, value in expected.items():
        assert _same_bits(plain[key], value), key
        assert _same_bits(arrays[key], value), key
    with zipfile.ZipFile(written) as zf:
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zf.infolist())


def test_a_file_of_the_previous_version_loads_as_before(written, tmp_path):
    """The previous version wrote numpy.savez (stored members): read_npz and sample read it the same."""
    arrays, meta = read_npz(written, "results file")
    old = tmp_path / "old.npz"
    with open(old, "wb") as handle:
        np.savez(handle, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    with zipfile.ZipFile(old) as zf:
        assert all(i.compress_type == zipfile.ZIP_STORED for i in zf.infolist())
    again, meta_again = read_npz(old, "results file")
    assert meta_again == meta and list(again) == list(arrays)
    assert all(_same_bits(again[k], arrays[k]) for k in arrays)
    assert old.stat().st_size > 5 * written.stat().st_size  # (measured: about 8 times smaller)
    for how in ("centres", "random"):
        a = sampling.sample(old, how=how, per_box=2, tolerance="default")
        b = sampling.sample(written, how=how, per_box=2, tolerance="default")
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_read_npz_only_reads_the_keys_asked_for(written):
    arrays, meta = read_npz(written, "results file", only=("feasible_lo", "feasible_hi", "nothing"))
    assert sorted(arrays) == ["feasible_hi", "feasible_lo"] and meta["kind"] == "ivdesign results"


def test_checkpoints_are_deflated_faster_and_levels_are_chosen(tmp_path):
    arrays = {"x": np.linspace(0, 1, 20000), "n": np.arange(5, dtype=np.uint64)}
    for kind, level in (("ivdesign checkpoint", 1), ("ivdesign results", 6)):
        path = write_npz(tmp_path / f"{level}.npz", arrays, {"kind": kind})
        with zipfile.ZipFile(path) as zf:
            info = zf.getinfo("x.npy")
            assert info.compress_type == zipfile.ZIP_DEFLATED
        got, meta = read_npz(path, "file")
        assert meta["kind"] == kind and all(_same_bits(got[k], arrays[k]) for k in arrays)
    stored = write_npz(tmp_path / "0.npz", arrays, {"kind": "x"}, level=0)
    with zipfile.ZipFile(stored) as zf:
        assert zf.getinfo("x.npy").compress_type == zipfile.ZIP_STORED
    with pytest.raises(ValueError):  # no pickle, ever
        with open(tmp_path / "obj.npz", "wb") as handle:
            _savez(handle, {"o": np.array([{}], dtype=object)}, 6)


def test_a_deflated_checkpoint_resumes_to_the_same_paving(wrist, tmp_path):
    whole = solve(wrist, Options(poses="points", eps_scale=2.0))
    checkpoint = tmp_path / "r.checkpoint.npz"
    stopped = solve(wrist, Options(poses="points", eps_scale=2.0, max_boxes=2000, checkpoint=checkpoint,
                                   out=tmp_path / "r.npz"))
    assert not stopped.meta["complete"] and checkpoint.is_file()
    with zipfile.ZipFile(checkpoint) as zf:
        assert zf.getinfo("work_lo.npy").compress_type == zipfile.ZIP_DEFLATED
    resumed = solve(wrist, Options(poses="points", eps_scale=2.0, resume=checkpoint, out=tmp_path / "r.npz"))
    for c in ("feasible", "neglected", "infeasible"):
        a, b = whole.solver.paving.boxes(c), resumed.solver.paving.boxes(c)
        order_a, order_b = np.lexsort(a[0].T), np.lexsort(b[0].T)
        assert np.array_equal(a[0][order_a], b[0][order_b]) and np.array_equal(a[1][order_a], b[1][order_b])


@pytest.mark.parametrize("how, per_box", [("centres", 1), ("random", 3), ("grid", 2)])
def test_the_indexed_tolerance_test_keeps_the_designs_the_previous_test_kept(written, how, per_box):
    lo, hi, meta = sampling.load_boxes(written)
    designs, _ = sampling.draw(lo, hi, how, per_box, grid=per_box, seed=3)
    designs = designs[::max(1, len(designs) // 6000)]  # (the all-pairs test is slow)
    tol = sampling.parse_tolerance("default", meta["design_names"], meta["epsilon"])
    others = sampling.other_boxes(written, "feasible")  # (as sample passes them: quick rejections)
    assert len(others[0]) > 10000
    old = sampling.tolerance_inside_brute(designs, tol, lo, hi)
    assert np.array_equal(sampling.tolerance_inside(designs, tol, lo, hi), old)
    assert np.array_equal(sampling.tolerance_inside(designs, tol, lo, hi, others=others), old)
    assert 0 < old.sum() < len(old)
    quarter = tol / 4  # a smaller tolerance keeps more: both kinds of answer are compared
    old = sampling.tolerance_inside_brute(designs, quarter, lo, hi)
    assert np.array_equal(sampling.tolerance_inside(designs, quarter, lo, hi), old)
    assert np.array_equal(sampling.tolerance_inside(designs, quarter, lo, hi, others=others), old)


def test_the_index_finds_every_box_meeting_a_query(written):
    lo, hi, _ = sampling.load_boxes(written)
    index = sampling.BoxIndex(lo, hi)
    rng = np.random.default_rng(5)
    centre = lo.min(axis=0) + rng.uniform(size=(300, lo.shape[1])) * (hi.max(axis=0) - lo.min(axis=0))
    width = (hi - lo).mean(axis=0) * rng.uniform(0, 3, size=(300, 1))
    qlo, qhi = centre - width, centre + width
    q, at = index.meeting(qlo, qhi)
    got = set(zip(q.tolist(), index.order[at].tolist()))
    meets = np.all((lo[None] < qhi[:, None]) & (hi[None] > qlo[:, None]), axis=2)
    assert got == set(zip(*map(list, np.nonzero(meets))))
    assert np.all(np.diff(q) >= 0)
    few = sampling.BoxIndex(lo[:5], hi[:5])  # a single level
    q, at = few.meeting(qlo, qhi)
    assert set(zip(q.tolist(), few.order[at].tolist())) == set(zip(*map(list, np.nonzero(meets[:, :5]))))


def test_progress_only_when_asked(written, capsys, monkeypatch):
    lo, hi, meta = sampling.load_boxes(written)
    designs, _ = sampling.draw(lo, hi, "centres")
    tol = sampling.parse_tolerance("default", meta["design_names"], meta["epsilon"])
    sampling.tolerance_inside(designs, tol, lo, hi)  # (stderr is not a terminal here)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sampling._Status, "EVERY", 0.0)
    monkeypatch.setattr(sampling, "BATCH", 256)
    sampling.tolerance_inside(designs, tol, lo, hi, progress=True)
    err = capsys.readouterr().err
    assert "ivdesign sample: tolerance test" in err and "designs" in err and err.endswith("\r\033[K")
