"""The compiled kernels against filterpy and against their own pure-Python path.

Steps are recorded from a simulated drive through the shipped pipeline (the nonlinear plant,
the loaded truck, a near-limit curve so the axles saturate): every call of a kernel with its
arguments. filterpy's own ``KalmanFilter.predict`` and ``update`` (Joseph form) then take the
same steps beside the kernel; and each kernel's Python original (``.py_func``, what runs
where numba is missing) takes them beside the compiled one.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from roll_predictor.kernels import axles, compiler, horizon, imu, kalman
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import run_core
from roll_predictor.plant import random_normal_driving, simulate

KERNELS = {"predict": kalman, "gated_update": kalman, "anchored_loop": horizon,
           "spread": horizon, "learn": axles, "innovation": imu}


def _copied(value):
    return value.copy() if isinstance(value, np.ndarray) else value


@functools.lru_cache(maxsize=1)
def _recorded() -> dict[str, list[tuple]]:
    compiler.warm_up()  # its example calls are not the drive's
    calls: dict[str, list[tuple]] = {name: [] for name in KERNELS}
    originals = {name: getattr(module, name) for name, module in KERNELS.items()}

    def recorder(name):
        def call(*args):
            calls[name].append(tuple(_copied(a) for a in args))
            return originals[name](*args)
        return call

    for name, module in KERNELS.items():
        setattr(module, name, recorder(name))
    try:
        truck = PRESETS["paper_loaded"]
        run = simulate(random_normal_driving(20.0, seed=3, near_limit=1), truck, seed=3)
        run_core(run, truck)
    finally:
        for name, module in KERNELS.items():
            setattr(module, name, originals[name])
    return calls


def _scale(x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-entry scales: ``max(|x_i|, std_i)`` and ``std_i std_j``."""
    std = np.sqrt(np.diag(P))
    return np.maximum(np.abs(x), std), np.outer(std, std)


def _assert_close(ours, theirs, scale, tol=1e-12):
    assert np.all(np.abs(np.asarray(ours) - np.asarray(theirs)) <= tol * scale)


def test_the_drive_exercises_every_kernel_and_the_gate():
    calls = _recorded()
    assert all(len(c) > 100 for c in calls.values()), {k: len(c) for k, c in calls.items()}
    sizes = {args[2].shape for args in calls["gated_update"]}
    assert (3, 11) in sizes  # three channels, roll-gyro bias state


def test_predict_is_filterpys_predict():
    for x, P, F, Q, G, u in _recorded()["predict"][::7]:
        kf = KalmanFilter(dim_x=len(x), dim_z=1, dim_u=1)
        kf.x, kf.P, kf.F, kf.Q, kf.B = x.copy(), P.copy(), F, Q, G[:, None]
        kf.predict(u=np.array([u]))
        x1, P1 = kalman.predict(x, P, F, Q, G, u)
        sx, sp = _scale(kf.x, kf.P)
        _assert_close(x1, kf.x, sx)
        _assert_close(P1, kf.P, sp)


def test_gated_update_is_filterpys_joseph_update_on_the_accepted_channels():
    compared = 0
    for x, P, h, y, var, threshold, most, counts, hold_from in _recorded()["gated_update"]:
        if hold_from < len(x):
            continue  # a restart settling: gains held, not filterpy's update
        x1, P1, status, _, nis = kalman.gated_update(x, P, h, y, var, threshold, most,
                                                     counts.copy(), hold_from)
        keep = np.flatnonzero(status)
        if keep.size == 0:
            assert np.isnan(nis) and x1 is x
            continue
        hk = h[keep]
        kf = KalmanFilter(dim_x=len(x), dim_z=keep.size)
        kf.x, kf.P = x.copy(), P.copy()
        kf.update(y[keep] + hk @ x, R=np.diag(var[keep]), H=hk)  # innovation y (linearised)
        sx, sp = _scale(kf.x, kf.P)
        _assert_close(x1, kf.x, sx)
        _assert_close(P1, kf.P, sp)
        assert nis == pytest.approx(float(kf.y @ kf.SI @ kf.y), rel=1e-12)
        compared += 1
    assert compared > 100


def test_the_gate_rejects_and_readmits_as_configured():
    x, P, h = np.zeros(4), np.eye(4), np.eye(2, 4)
    counts = np.array([0, 4])
    y = np.array([10.0, 10.0])  # NIS 50 against S = 2
    x1, _, status, nis_each, _ = kalman.gated_update(x, P, h, y, np.ones(2), 30.0, 4, counts, 4)
    assert status.tolist() == [0, 2] and counts.tolist() == [1, 0]
    assert nis_each.tolist() == [50.0, 50.0]
    assert x1[1] == pytest.approx(5.0) and x1[0] == 0.0  # only the readmitted channel
    _, P2, _, _, _ = kalman.gated_update(x, P, h, np.zeros(2), np.ones(2), 30.0, 4, counts, 1)
    assert P2[1, 1] == 1.0 and P2[0, 0] == pytest.approx(0.5)  # state 1 held: considered


@pytest.mark.skipif(not compiler.COMPILED, reason="numba not installed: one path only")
@pytest.mark.parametrize("name", list(KERNELS))
def test_the_pure_python_path_gives_the_compiled_results(name):
    compiled = getattr(KERNELS[name], name)
    for args in _recorded()[name][::5]:
        ours = compiled(*[_copied(a) for a in args])
        python = compiled.py_func(*[_copied(a) for a in args])
        ours = ours if isinstance(ours, tuple) else (ours,)
        python = python if isinstance(python, tuple) else (python,)
        for a, b in zip(ours, python):
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            scale = np.maximum(np.abs(b), np.max(np.abs(b), initial=1.0) * 1e-3)
            assert np.array_equal(np.isnan(a), np.isnan(b))
            _assert_close(np.nan_to_num(a), np.nan_to_num(b), scale)


def test_without_numba_the_pure_python_kernels_run_and_say_so():
    env = {**os.environ, compiler.BACKEND_VARIABLE: "python"}
    code = ("from roll_predictor.kernels import compiler, kalman; import numpy as np; "
            "print(compiler.COMPILED, kalman.predict(np.ones(2), np.eye(2), np.eye(2), "
            "np.eye(2), np.ones(2), 0.5)[0].tolist())")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True)
    assert done.stdout.split("\n")[0] == "False [1.5, 1.5]"
    assert done.stderr.count("roll_predictor kernels: pure Python") == 1


def test_an_unwritable_install_caches_under_ros_home_or_the_user_cache(tmp_path, monkeypatch):
    real_access = os.access
    monkeypatch.setattr(compiler.os, "access",
                        lambda p, m: False if str(p) == str(compiler._SOURCE)
                        else real_access(p, m))
    assert compiler.cache_dir({"ROS_HOME": str(tmp_path / "ros")}) == str(
        tmp_path / "ros" / "roll_predictor" / "numba")
    assert compiler.cache_dir({"XDG_CACHE_HOME": str(tmp_path / "xdg")}) == str(
        tmp_path / "xdg" / "roll_predictor" / "numba")
    assert compiler.cache_dir({"NUMBA_CACHE_DIR": "/somewhere"}) == "/somewhere"
    (tmp_path / "file").write_text("")
    assert compiler.cache_dir({"ROS_HOME": str(tmp_path / "file")}) == ""  # nowhere: no cache


def test_the_compiled_convolution_is_numpys():
    psd, moment = np.random.default_rng(1).uniform(size=(2, 60))
    ours = horizon._causal_loop(psd, moment)
    np.testing.assert_allclose(ours, horizon._causal_numpy(psd, moment), rtol=1e-12, atol=0.0)
