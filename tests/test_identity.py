"""Bit-identity regression: fixed-seed runs of the mill (every swap scheme, crushing law and
mechanism set, continuous operation) and of both lab drums on small synthetic kinematics,
each reduced to one SHA-256 digest of every final array (sizes, every carried row, ring
offsets, the whole history but its wall times; the lab drums' indices, states, sizes and
colours). tests/data/identity.json holds the digests the code gave before its last
restructuring; a change of any result, however small, fails here and names the run.

The last bits of a float depend on more than the code: the OpenBLAS kernels numpy and scipy
pick for the CPU (the lab drums' stream function is a sparse solve; the Haswell and SkylakeX
kernels give different digests for the same code) and the widest SIMD target numpy dispatches
its ufuncs to. The reference therefore holds one set of digests per such platform, and a
platform it has none for is skipped with its name and the command that adds it.

A deliberate change of results rewrites the reference, and says so in its commit; --write keeps
only this platform's digests (the others' would be stale), --add adds this platform's to the others
(OPENBLAS_CORETYPE=SkylakeX, say, runs another platform's kernels where the CPU has them):

    python -m tests.test_identity --write
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg  # noqa: F401  (loads scipy's OpenBLAS, which platform() names)
from numpy._core._multiarray_umath import __cpu_features__

from hetmill.kinematics import run_kinematics
from hetmill.kinematics.drum import DrumParameters, rolling_drum_fields
from hetmill.model.config import MillConfig
from hetmill.model.solver import run_mill
from hetmill.scenes.lab_drum.run import LabDrumConfig, run_lab_drum

REFERENCE = Path(__file__).with_name("data") / "identity.json"
SPEED_RPM = 60 / (2 * np.pi)  # the synthetic mill's 1 rad/s
# one swap pass, pinned: the digests were taken at that setting (the default is now 16)
BATCH = {"revolutions": 2.0, "output_revolutions": (0, 1, 2), "swap_passes": 1}
MILL_CASES = {
    "pair_M30": {**BATCH, "M": 30},
    "pair_M8_passes3": {**BATCH, "M": 8, "swap_passes": 3},
    "paper_M8": {**BATCH, "M": 8, "scheme": "paper"},
    **{f"{law}_M8": {**BATCH, "M": 8, "crushing_law": {"model": law}} for law in ("quenched", "damage", "annealed")},
    "crush_only_M8": {**BATCH, "M": 8, "segregation": False, "mixing": False},
    "continuous_M8": dict(M=8, swap_passes=1, operation="continuous", throughput_t_per_h=190.0, speed_rpm=SPEED_RPM,
                          charge_mass_t=1.0, grate_size_mm=300.0, output_revolutions=(0, 1), frames_per_revolution=1,
                          n_tracers=3, max_revolutions=6, product_window_residence_times=1),
}
LAB_CASES = {
    "lab_mixing": (DrumParameters(0.138, 4.5, 0.5, 20.6, 1.8e-3, 1100.0, grid_cells=80),
                   dict(scene="mixing", M=4, revolutions=1.0, swap_passes=4)),
    "lab_segregation": (DrumParameters(0.32, 5.0, 0.4, 30.0, 1.5e-3, 2500.0, grid_cells=80),
                        dict(scene="segregation", M=10, c0_per_s=0.2, revolutions=1.0)),
}


def platform() -> str:
    """The OpenBLAS kernel of every OpenBLAS loaded and numpy's widest SIMD target on this CPU."""
    libraries = sorted({line.split()[-1] for line in Path("/proc/self/maps").read_text().splitlines()
                        if "openblas" in line and ".so" in line})
    cores = []
    for path in libraries:
        library = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            if hasattr(library, name):
                corename = getattr(library, name)
                corename.restype = ctypes.c_char_p
                cores.append(corename().decode())
                break
    widest = [feature for feature, found in __cpu_features__.items() if found][-1]
    return f"openblas {'/'.join(sorted(set(cores))) or 'none'}, numpy {widest}"


def digest(arrays: dict) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        for part in (name, str(a.dtype), str(a.shape)):
            h.update(part.encode())
        h.update(a.tobytes())
    return h.hexdigest()


def mill_digest(kin, options: dict) -> str:
    result = run_mill(kin, MillConfig.from_dict(options), progress=False)
    state = result.state
    arrays = {"sizes": state.sizes, "carried": state.carried, "offsets": state.offsets, "step": np.array(state.step)}
    arrays.update({f"history_{k}": np.asarray(v) for k, v in result.history.__dict__.items() if k != "wall_s"})
    if result.operation is not None:
        arrays.update({f"operation_{k}": np.asarray(v) for k, v in result.operation.arrays().items()})
    return digest(arrays)


def lab_digest(drum: DrumParameters, options: dict) -> str:
    kin = run_kinematics(rolling_drum_fields(drum), n_streamlines=6, steps_per_revolution=120)
    r = run_lab_drum(kin, LabDrumConfig(index_per_revolution=8, sample_bins=6, **options))
    arrays = {"index": r.index, "states": r.states, "sizes": r.sizes, "swaps": np.array(r.swaps)}
    if r.colours is not None:
        arrays["colours"] = r.colours
    return digest(arrays)


def all_digests(kin) -> dict:
    return {**{name: mill_digest(kin, options) for name, options in MILL_CASES.items()},
            **{name: lab_digest(*case) for name, case in LAB_CASES.items()}}


@pytest.mark.regression
def test_every_fixed_seed_run_is_bit_identical_to_the_reference(mill_kinematics):
    here = platform()
    references = json.loads(REFERENCE.read_text())
    if here not in references:
        pytest.skip(f"no reference digests for this platform ({here}; the reference has {sorted(references)}): "
                    "python -m tests.test_identity --add adds them")
    reference = references[here]
    assert set(reference) == set(MILL_CASES) | set(LAB_CASES)
    changed = [name for name, value in all_digests(mill_kinematics).items() if value != reference[name]]
    assert not changed, f"results changed for {changed} (tests/data/identity.json)"


if __name__ == "__main__" and {"--write", "--add"} & set(sys.argv):
    sys.path.insert(0, str(Path(__file__).parent))
    from conftest import synthetic_mill_kinematics

    references = json.loads(REFERENCE.read_text()) if "--add" in sys.argv else {}
    references[platform()] = all_digests(synthetic_mill_kinematics())
    REFERENCE.write_text(json.dumps(references, indent=1, sort_keys=True) + "\n")
