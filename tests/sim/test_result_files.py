"""Result.load on files that are not what they claim (issue 8, section 6): one ValueError naming the path,
never another exception, a wrong Result or a huge allocation."""

import io
import json
import os
import zipfile

import numpy as np
import pytest

import torquelab as tl


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, tl.control.PD(20.0, 4.0), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0, 0])
    path = tmp_path_factory.mktemp("r") / "run.npz"
    res.save(path)
    return res, path.read_bytes()


def _members(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    return out.getvalue()


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


def _with_header(data: bytes, change) -> bytes:
    members = _members(data)
    header = json.loads(str(np.load(io.BytesIO(members["header.npy"]))))
    change(header)
    members["header.npy"] = _npy(np.array(json.dumps(header)))
    return _zip(members)


def _refused(tmp_path, blob: bytes, name="bad.npz"):
    path = tmp_path / name
    path.write_bytes(blob)
    with pytest.raises(ValueError, match=r"path: '.*bad.npz' is not a valid torquelab result file"):
        tl.Result.load(path)


def test_a_good_file_loads(saved, tmp_path):
    res, data = saved
    (tmp_path / "ok.npz").write_bytes(data)
    back = tl.Result.load(tmp_path / "ok.npz")
    np.testing.assert_array_equal(back.q, res.q)


def test_empty_truncated_and_foreign_files(saved, tmp_path):
    _, data = saved
    for blob in (b"", data[: len(data) // 2], data[:-10], b"PK\x03\x04garbage", b"hello",
                 _zip({"readme.txt": b"not a result"})):
        _refused(tmp_path, blob)
    # a plain numpy npz with other arrays
    buf = io.BytesIO()
    np.savez(buf, a=np.zeros(3))
    _refused(tmp_path, buf.getvalue())


def test_bit_flips_never_give_another_exception(saved, tmp_path):
    _, data = saved
    rng = np.random.default_rng(0)
    for _ in range(40):
        blob = bytearray(data)
        for i in rng.integers(0, len(blob), 3):
            blob[i] ^= 1 << int(rng.integers(0, 8))
        path = tmp_path / "flip.npz"
        path.write_bytes(bytes(blob))
        try:
            tl.Result.load(path)  # a flip inside array data can still be a valid file
        except ValueError as exc:
            assert "is not a valid torquelab result file" in str(exc)


@pytest.mark.parametrize("change", [
    lambda h: h.update(success="false"),  # a string is not a bool (it loaded as success=True)
    lambda h: h.update(status="0"),
    lambda h: h.update(shape=[10**12, 2, 0]),
    lambda h: h.update(shape=[3, 2]),
    lambda h: h.update(joint_names=["a"]),
    lambda h: h.update(reference_kind="cartesian"),
    lambda h: h.update(torque_limits=["x", 1.0]),
    lambda h: h.update(spec="rm -rf /"),
    lambda h: h.update(format="torquelab.Result/1"),
])
def test_wrong_header_types_and_shapes_are_refused(saved, tmp_path, change):
    _refused(tmp_path, _with_header(saved[1], change))


def test_arrays_of_mismatched_length_are_refused(saved, tmp_path):
    members = _members(saved[1])
    members["q.npy"] = _npy(np.zeros((3, 2)))
    _refused(tmp_path, _zip(members))


def test_an_object_array_is_refused_without_unpickling(saved, tmp_path):
    members = _members(saved[1])
    members["q.npy"] = _npy(np.array([{"x": 1}] * 2, dtype=object))
    _refused(tmp_path, _zip(members))


def test_a_small_file_cannot_declare_a_huge_array(saved, tmp_path):
    """A crafted header that declares a huge shape is refused from the zip directory, before any read."""
    members = _members(saved[1])
    K = 10**9
    header = json.loads(str(np.load(io.BytesIO(members["header.npy"]))))
    header["shape"] = [K, 2, 0]
    members["header.npy"] = _npy(np.array(json.dumps(header)))
    fake = io.BytesIO()
    np.lib.format.write_array_header_1_0(fake, {"descr": "<f8", "fortran_order": False, "shape": (K, 2)})
    members["q.npy"] = b"\x93NUMPY\x01\x00" + fake.getvalue()[8:]
    _refused(tmp_path, _zip(members))


def test_deeply_nested_json_is_refused(saved, tmp_path):
    members = _members(saved[1])
    members["header.npy"] = _npy(np.array("[" * 100000 + "]" * 100000))
    _refused(tmp_path, _zip(members))


def test_a_folder_or_a_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="path: no result file"):
        tl.Result.load(tmp_path / "missing.npz")
    with pytest.raises(FileNotFoundError, match="path: no result file"):
        tl.Result.load(tmp_path)
    with pytest.raises(ValueError, match="path: expected a file path"):
        tl.Result.load(3)
    assert os.listdir(tmp_path) == []
