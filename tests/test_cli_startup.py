"""Start-up of the study commands: what a command imports, and the small placements' solver.

A small placement (:data:`coilpath.kinematics.NUMPY_HANDLE_TIMES`) is vectorised instead
of compiled, so ``coilpath trajectory`` never imports numba, scipy.special or the collision
studies; the files it writes are the same byte for byte as with the compiled kernel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from coilpath import kinematics
from coilpath.cli import main
from coilpath.studies.min_pitch import NUMPY_PITCH_HANDLES

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _modules_after(code: str, tmp_path: Path) -> set[str]:
    """The modules a fresh interpreter has loaded after running ``code`` (in ``tmp_path``)."""
    script = f"import json, sys\n{code}\nprint(json.dumps(sorted(sys.modules)))"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=True
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_the_trajectory_command_loads_no_compiled_kernel_scipy_or_collision(tmp_path):
    mods = _modules_after("from coilpath.cli import main\nmain(['trajectory', '-q', '-o', 'out'])", tmp_path)
    assert (tmp_path / "out" / "result1.xlsx").is_file()
    heavy = {"numba", "scipy.special", "coilpath._chain_kernel", "coilpath.collision", "coilpath.turn", "matplotlib"}
    assert mods & heavy == set()
    # Only the study it runs: the other study modules stay unloaded.
    assert {m for m in mods if m.startswith("coilpath.studies.")} == {"coilpath.studies.trajectory"}


#: What a study command on the default scenario must not load: the compiled kernels and numba (~0.8 s with its
#: CPU target), scipy.optimize and scipy.spatial (the numpy broad phase and coilpath.roots stand in), the figures.
_HEAVY = {"numba", "scipy.optimize", "scipy.spatial", "coilpath._chain_kernel", "coilpath.collision._grid"}
_HEAVY |= {"matplotlib", "dask", "distributed", "pymoo"}


@pytest.mark.parametrize(
    ("command", "written"),
    [
        ("trajectory", "result1.xlsx"),
        ("contact", "result2.xlsx"),
        ("turnaround", "result4.xlsx"),
        ("max-speed", None),
        ("min-pitch", None),
    ],
)
def test_the_study_commands_load_no_numba_scipy_optimize_or_figures(command, written, tmp_path):
    mods = _modules_after(f"from coilpath.cli import main\nmain([{command!r}, '-q', '-o', 'out'])", tmp_path)
    assert (tmp_path / "out" / (written or "summary.json")).is_file()
    assert mods & _HEAVY == set()
    # Quiet: nothing printed through rich, so rich is never imported; the default scenario reads no TOML.
    assert {m for m in mods if m == "rich" or m.startswith("rich.")} == set()
    assert "tomllib" not in mods
    assert {"coilpath.paths.clothoid", "coilpath.paths.route"} & mods == set()  # the paper's paths need neither


@pytest.mark.parametrize("command", ["max-speed", "contact"])
def test_a_study_command_on_the_default_scenario_builds_no_scenario_validator(command, tmp_path):
    # The default scenario is valid by construction and the command's switches are turned off
    # without validating again: pydantic never builds the scenario's schemas (~30 ms).
    code = (
        f"from coilpath.cli import main\nmain([{command!r}, '-q', '-o', 'out'])\n"
        "from coilpath.scenario import model\n"
        "names = ('Scenario', 'StudiesSpec', 'TurnSpec', 'SpeedProfileStudy', 'DesignSpec')\n"
        "assert not any(getattr(model, n).__pydantic_complete__ for n in names)\n"
        "model.Scenario()\nassert model.Scenario.__pydantic_complete__\n"  # (what the check sees when one is built)
    )
    _modules_after(code, tmp_path)
    assert (tmp_path / "out" / "summary.json").is_file()


def test_the_output_folders_take_their_names_from_os_urandom_without_secrets(tmp_path):
    # coilpath.output alone (recent pydantic versions import secrets themselves): no hashlib and OpenSSL for a name.
    assert {"secrets", "hashlib"} & _modules_after("import coilpath.output", tmp_path) == set()


def test_a_study_command_that_prints_uses_rich(tmp_path):
    mods = _modules_after("from coilpath.cli import main\nmain(['turnaround', '-o', 'out'])", tmp_path)
    assert {"rich.console", "rich.table"} <= mods


_PLUGINS = (
    "import os, sys\nfrom coilpath.cli import main\nimport pydantic.plugin._loader as loader\n"
    # A flag: its scenario is validated (the default scenario alone never is, so no plugin could observe it).
    "sys.argv = ['coilpath', 'max-speed', '--radius', '4.5', '-q', '-o', 'out']\n"
    "try:\n    main()\nexcept SystemExit:\n    pass\n"
    "import gc\nprint(repr(os.environ.get('PYDANTIC_DISABLE_PLUGINS')), loader._plugins is None, gc.get_threshold(),"
    " gc.get_freeze_count() > 0)"
)


@pytest.mark.parametrize(("given", "expected"), [(None, "'__all__' True"), ("", "'' False")])
def test_the_console_script_skips_the_pydantic_plugin_scan_unless_told(given, expected, tmp_path):
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("PYDANTIC_DISABLE_PLUGINS", None)
    if given is not None:
        env["PYDANTIC_DISABLE_PLUGINS"] = given  # an explicit value (empty: scan) is the user's
    out = subprocess.run(
        [sys.executable, "-c", _PLUGINS], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=True
    )
    import gc

    from coilpath.cli import GC_ALLOCATIONS

    # The console script's process also collects cycles less often (its start-up's containers live to its end)
    # and leaves what it made to the process's end (frozen: no collection walks it at shutdown).
    assert out.stdout.strip().splitlines()[-1] == f"{expected} {(GC_ALLOCATIONS, *gc.get_threshold()[1:])} True"
    assert (tmp_path / "out" / "summary.json").is_file()


_BLAS = (
    "import os, sys\nfrom coilpath.cli import main\nsys.argv = ['coilpath', 'max-speed', '-q', '-o', 'out']\n"
    "try:\n    main()\nexcept SystemExit:\n    pass\n"
    # numpy is loaded and the command done: the process's threads are OpenBLAS's (numba never started).
    "assert 'numpy' in sys.modules and 'numba' not in sys.modules\n"
    "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))"
)


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts the threads in /proc (Linux)")
@pytest.mark.parametrize(
    ("given", "expected"),
    [({}, "1 1"), ({"OPENBLAS_NUM_THREADS": "2"}, "2 2"), ({"OMP_NUM_THREADS": "2"}, "None 2")],
)
def test_the_console_script_runs_one_openblas_thread_unless_told(given, expected, tmp_path):
    from coilpath.cli import BLAS_THREAD_VARIABLES

    env = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    env |= {"PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""), **given}
    out = subprocess.run(
        [sys.executable, "-c", _BLAS], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=True
    )
    value, threads = expected.split()
    # The user's choice is kept (OpenMP's variable is OpenBLAS's too); two threads only where there are 2 cores.
    assert out.stdout.strip().splitlines()[-1] == f"{value} {min(int(threads), os.cpu_count() or 1)}"


def test_main_called_as_a_library_leaves_the_environment_alone(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("PYDANTIC_DISABLE_PLUGINS", raising=False)
    import gc

    from coilpath.cli import BLAS_THREAD_VARIABLES

    blas = {k: os.environ.get(k) for k in BLAS_THREAD_VARIABLES}
    before, frozen = gc.get_threshold(), gc.get_freeze_count()
    assert main(["--version"]) == 0
    assert "PYDANTIC_DISABLE_PLUGINS" not in os.environ
    assert all(os.environ.get(k) == v for k, v in blas.items())  # unset ones stay unset
    assert gc.get_threshold() == before and gc.get_freeze_count() == frozen


def test_help_loads_no_numpy(tmp_path):
    mods = _modules_after(
        "from coilpath.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass", tmp_path
    )
    assert "numpy" not in mods and "pydantic" not in mods and "coilpath.cli" in mods


def test_a_placement_past_the_threshold_is_compiled(tmp_path):
    code = (
        "from coilpath.formation import bench_dragon\nfrom coilpath.kinematics import place_chain\n"
        "from coilpath.studies import default_spiral_path\nf = bench_dragon()\n"
        "place_chain(default_spiral_path(f), f, [0.0, 1.0])\n"  # 2 lead positions: compiled (too few to vectorise)
    )
    assert "coilpath._chain_kernel" in _modules_after(code, tmp_path)
    code = "from coilpath.studies import trajectory\ntrajectory()\n"  # 301 × 224: vectorised
    assert "numba" not in _modules_after(code, tmp_path)
    # A study decides for all its placements: a small trajectory of 2 instants, or of a short chain, in numpy.
    code = "from coilpath.studies import trajectory\nfrom coilpath.formation import Formation\n"
    code += "trajectory(t_end=300.0, dt=300.0)\ntrajectory(Formation.uniform(8, 2.2, 0.3, 0.275), t_end=20.0)\n"
    assert "numba" not in _modules_after(code, tmp_path)


def test_the_kernel_constants_read_before_it_loads_are_the_kernels():
    from coilpath import _chain_kernel

    for name, value in kinematics._KERNEL_CONSTANTS.items():
        assert getattr(_chain_kernel, name) == value, name


def _files(folder: Path) -> dict[str, bytes]:
    """Every file a command wrote, workbooks member by member (bar their creation time)."""
    out = {}
    for p in sorted(folder.iterdir()):
        if p.name == ".coilpath-manifest.json":
            continue  # names the run's time
        if p.suffix == ".xlsx":
            with zipfile.ZipFile(p) as z:
                out |= {f"{p.name}:{n}": z.read(n) for n in z.namelist() if n != "docProps/core.xml"}
        else:
            out[p.name] = p.read_bytes()
    return out


@pytest.mark.parametrize(("command", "workbook"), [("trajectory", "result1.xlsx"), ("turnaround", "result4.xlsx")])
def test_vectorised_and_compiled_placements_write_the_same_files(command, workbook, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([command, "-q", "-o", "vectorised"]) == 0
    monkeypatch.setattr(kinematics, "NUMPY_HANDLE_TIMES", 0)  # every placement compiled,
    monkeypatch.setattr(kinematics, "NUMPY_FORMATION_HANDLES", 0)  # the small studies' too
    assert main([command, "-q", "-o", "compiled"]) == 0
    a, b = _files(tmp_path / "vectorised"), _files(tmp_path / "compiled")
    assert any(k.startswith(f"{workbook}:xl/worksheets/") for k in a)
    assert a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []


def test_the_default_trajectory_is_vectorised_and_agrees_with_the_compiled_one(monkeypatch):
    from coilpath.studies import trajectory

    n_times, n_handles = 301, 224  # the default table: under the threshold, enough times
    assert min(n_times, n_handles) >= kinematics.NUMPY_MIN and n_times * n_handles <= kinematics.NUMPY_HANDLE_TIMES
    v = trajectory().state
    monkeypatch.setattr(kinematics, "NUMPY_HANDLE_TIMES", 0)
    c = trajectory().state
    assert v.xy.shape == (n_times, n_handles, 2)
    np.testing.assert_allclose(v.xy, c.xy, rtol=0, atol=1e-11)
    np.testing.assert_allclose(v.speed, c.speed, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(v.segment, c.segment)


def test_lazy_packages_keep_their_names(tmp_path):
    # A study's submodule of the same name imported first: the package still gives the study.
    code = (
        "from coilpath.studies.first_contact import first_contact as f\n"
        "import coilpath.studies.trajectory\n"
        "from coilpath import collision, studies\n"
        "assert studies.first_contact is f and callable(studies.trajectory), studies.trajectory\n"
        "assert studies.trajectory.__module__ == 'coilpath.studies.trajectory'\n"
        "assert set(studies.__all__) <= set(dir(studies)) and set(collision.__all__) <= set(dir(collision))\n"
        "assert all(callable(getattr(studies, n)) for n in studies.__all__)\n"
        "assert collision.clearance.__module__ == 'coilpath.collision.exact'\n"
    )
    assert "coilpath.studies.probability" in _modules_after(code, tmp_path)
    # The paths package: its clothoids and routes on first use, under the same names.
    code = (
        "import coilpath.paths as p\n"
        "assert 'coilpath.paths.route' not in __import__('sys').modules\n"
        "from coilpath.paths import route_path, Clothoid\n"
        "assert route_path.__module__ == 'coilpath.paths.route' and Clothoid.__module__ == 'coilpath.paths.clothoid'\n"
        "assert set(p.__all__) <= set(dir(p)) and all(getattr(p, n) is not None for n in p.__all__)\n"
    )
    assert {"coilpath.paths.route", "coilpath.paths.clothoid"} <= _modules_after(code, tmp_path)
    # A clearance alone loads neither the probability's scipy.special nor its module.
    mods = _modules_after("from coilpath.collision import clearance", tmp_path)
    assert mods & {"scipy.special", "coilpath.collision.probability"} == set()


def test_a_figure_laid_out_once_is_savefigs_picture_pixel_for_pixel(tmp_path):
    from matplotlib.image import imread

    from coilpath.plot.base import FIGURE_DPI, new_figure, save_figure

    def make():
        fig = new_figure((6.0, 3.5))
        a, b = fig.subplots(1, 2)
        im = a.imshow(np.arange(48.0).reshape(6, 8), aspect="auto")
        fig.colorbar(im, ax=a, label="speed ratio v_k / v_1")
        b.plot(np.linspace(0, 300, 50), np.sin(np.linspace(0, 6, 50)) * 1e4, label="clearance")
        b.set_xlabel("time t (s)")
        b.set_ylabel("a long label in metres (m)")
        b.tick_params(axis="x", labelrotation=30)
        b.legend(loc="upper right")
        fig.suptitle("laid out once: the same picture")
        return fig

    (written,) = save_figure(make(), tmp_path / "once", ("png",))
    fig = make()
    assert fig.get_layout_engine() is not None
    fig.savefig(tmp_path / "savefig.png", dpi=FIGURE_DPI)  # matplotlib's own layout pass, then the drawing
    a, b = imread(written), imread(tmp_path / "savefig.png")
    assert a.shape == b.shape and a.shape[0] == round(3.5 * FIGURE_DPI)
    assert (a == b).all()


def test_the_small_studies_choose_numpy_by_their_size():
    from coilpath.studies import first_contact_cost, max_lead_speed_cost, turn_motion_cost

    H = 224
    for cost in (first_contact_cost(), turn_motion_cost(), max_lead_speed_cost(n_profile=0)):
        assert cost.seconds <= kinematics.NUMPY_STUDY_SECONDS and kinematics.vectorised_formation(H, cost.seconds)
    # With the figures' speed-ratio profile too (a run's), and the minimum pitch's scans by their own rule.
    assert kinematics.vectorised_formation(H, max_lead_speed_cost().seconds)
    assert H <= NUMPY_PITCH_HANDLES < kinematics.NUMPY_FORMATION_HANDLES
    assert kinematics.vectorised_formation(kinematics.NUMPY_FORMATION_HANDLES + 1, 0.0) is None


def test_the_default_run_starts_no_numba(tmp_path):
    # Every study of the default run, its viewer and figures in numpy: numba's start (~0.5 s) is never paid.
    mods = _modules_after("from coilpath.cli import main\nmain(['run', '-q', '-o', 'out'])", tmp_path)
    out = tmp_path / "out"
    assert (out / "viewer.html").is_file() and (out / "figures" / "pitch_margin.png").is_file()
    assert {"numba", "coilpath._chain_kernel", "coilpath.collision._grid"} & mods == set()


def test_numpy_and_compiled_studies_agree_to_rounding_and_with_the_references(monkeypatch):
    import importlib

    from coilpath.studies import first_contact, max_lead_speed, min_pitch

    fc, ms, mp = first_contact(), max_lead_speed(n_profile=0), min_pitch()  # the numpy solver (small studies)
    monkeypatch.setattr(kinematics, "NUMPY_FORMATION_HANDLES", 0)  # now compiled
    monkeypatch.setattr(importlib.import_module("coilpath.studies.min_pitch"), "NUMPY_PITCH_HANDLES", 0)
    fc_c, ms_c, mp_c = first_contact(), max_lead_speed(n_profile=0), min_pitch()
    # The minimum pitch: the same bracket of the same contact, its root to the root finder's 1e-9 m.
    assert round(mp.pitch_m, 6) == round(mp_c.pitch_m, 6) == 0.450337 and abs(mp.pitch_m - mp_c.pitch_m) <= 1e-9
    assert mp.contact_bodies == mp_c.contact_bodies and np.array_equal(mp.scan_feasible, mp_c.scan_feasible)
    assert (round(fc.time_s, 6), fc.bodies) == (412.473838, (0, 8)) and fc.verified  # docs/validation.md
    assert fc.bodies == fc_c.bodies and abs(fc.time_s - fc_c.time_s) <= 1e-9
    np.testing.assert_allclose(fc.state.xy, fc_c.state.xy, rtol=0, atol=1e-9)
    assert (round(ms.speed_mps, 6), round(ms.peak_ratio, 6), ms.handle) == (1.246266, 1.604793, 3)
    assert abs(ms.speed_mps - ms_c.speed_mps) <= 1e-13 and abs(ms.peak_ratio - ms_c.peak_ratio) <= 1e-13
    # The peak is flat in the lead's position: found to the search's 1e-9 m, either solver's rounding within a few.
    assert ms.handle == ms_c.handle and abs(ms.at_lead_s_m - ms_c.at_lead_s_m) <= 1e-7
    assert ms.window_m == pytest.approx(ms_c.window_m, rel=0, abs=1e-9)
