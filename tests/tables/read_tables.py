#!/usr/bin/python3
"""Every table grainlab writes, read the way researchers read them, without options beyond the format's own
(docs/config.md "Output tables"): pandas.read_csv(path, sep="\\t", comment="#") and
numpy.genfromtxt(path, names=True). Column names, units and every value are checked against the HDF5 twin of
the table (results.h5 /series and /stages, collect.h5), so a shifted column, a lost row or a rounded number fails.

Runs a tiny triaxial test (~290 grains, 1 % strain), a tiny oedometer (~200 grains, one stage) and a sweep of
three short box runs; about 10 s on 2 cores.
Usage: read_tables.py --grainlab BIN --source SRC --work DIR     (exit 0 pass, 1 fail)
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from script_support import Checks, arguments, box_config, run, write_lattice_packing  # noqa: E402

try:
    import h5py
    import numpy as np
    import pandas as pd
except ImportError as e:  # exit 77: ctest reports a skip, not a pass
    print(f"SKIP: {e}; scripts/install-deps.sh installs python3-numpy, python3-pandas and python3-h5py")
    sys.exit(77)

check = Checks()


def h5_strings(values):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def units_line(path):
    """The `# units:` comment line (the second line), split as the file writes it."""
    with open(path) as f:
        f.readline()
        fields = f.readline().rstrip("\n").split("\t")
    return fields[1:] if fields[0] == "# units:" else None


def check_numeric_table(path, dataset, label):
    """A numeric table with a units line against its HDF5 twin (attributes columns, units; rows × columns)."""
    names = h5_strings(dataset.attrs["columns"])
    units = h5_strings(dataset.attrs["units"])
    want = dataset[()]
    df = pd.read_csv(path, sep="\t", comment="#")
    check(list(df.columns) == names, f"{label}: pandas columns = HDF5 columns ({len(names)})")
    check(all(df.dtypes[c].kind == "f" or df.dtypes[c].kind == "i" for c in df.columns),
          f"{label}: pandas reads every column as numbers")
    check(df.shape == want.shape, f"{label}: pandas shape {df.shape} = HDF5 {want.shape}")
    if df.shape == want.shape:
        # pandas' default float parser is not correctly rounded (within 2 ulp); its round-trip parser is exact
        check(np.allclose(df.to_numpy(dtype=float), want, rtol=5e-16, atol=0, equal_nan=True),
              f"{label}: pandas values = HDF5 within 2 ulp")
        exact = pd.read_csv(path, sep="\t", comment="#", float_precision="round_trip").to_numpy(dtype=float)
        check(np.array_equal(exact, want, equal_nan=True), f"{label}: pandas (float_precision='round_trip') = HDF5, exactly")
    arr = np.genfromtxt(path, names=True)
    check(list(arr.dtype.names) == names, f"{label}: numpy.genfromtxt(names=True) names = HDF5 columns")
    got = np.column_stack([arr[n] for n in arr.dtype.names]) if arr.dtype.names else np.empty(0)
    check(got.shape == want.shape and np.array_equal(got, want, equal_nan=True),
          f"{label}: numpy values = HDF5, exactly")
    check(units_line(path) == units, f"{label}: '# units:' line = HDF5 units")
    return df


def main():
    a = arguments("--source")
    work = a.work
    sand = os.path.join(os.path.abspath(a.source), "assets", "cuxhaven_sand.toml")

    # triaxial: series.tsv against results.h5 /series; compare_summary.tsv
    tx_cfg = os.path.join(work, "tx.toml")
    with open(tx_cfg, "w") as f:
        f.write(f'[job]\nkind = "triaxial"\nseed = 3\n[sand]\nfile = "{sand}"\n'
                '[genesis]\nfinal_edge = 1.5e-3\nexpected_void_ratio = 0.6\npacking_friction = 0.03\n'
                '[triaxial]\nconfining_stress = 200e3\nmax_axial_strain = 0.01\ninertial_number = 1e-3\n'
                'critical_state_from = 0.005\nrecord_strain_increment = 0.001\n')
    tx = os.path.join(work, "tx")
    run([a.grainlab, "run", tx_cfg, "--out", tx, "--threads", "2", "--quiet"])
    with h5py.File(os.path.join(tx, "results.h5")) as h5:
        df = check_numeric_table(os.path.join(tx, "series.tsv"), h5["series"], "triaxial series.tsv")
    # the column the issue found shifted: q is the deviator stress, not the next column (phi_mob)
    check("q" in df and "phi_mob" in df and np.allclose(df["q"], df["sigma_zz"] - 0.5 * (df["sigma_xx"] + df["sigma_yy"]),
                                                        rtol=1e-9, atol=1e-6),
          "triaxial series.tsv: q = sigma_zz - (sigma_xx + sigma_yy)/2 in its own column")
    run([a.grainlab, "compare", tx, "--out", os.path.join(work, "cmp")])
    cmp = pd.read_csv(os.path.join(work, "cmp", "compare_summary.tsv"), sep="\t", comment="#")
    check(list(cmp["run"]) == ["tx"] and cmp.shape[0] == 1, "compare_summary.tsv: one row, run 'tx'")

    # oedometer: stages.tsv against results.h5 /stages; series.tsv read alike by pandas and numpy
    oed = os.path.join(work, "oed")
    run([a.grainlab, "run", os.path.join(a.source, "assets", "oedometer", "small_test.toml"), "--out", oed,
         "--threads", "2", "--quiet", "--set", "oedometer.stages=[25e3]", "--set", "oedometer.height=0.006",
         "--set", "oedometer.diameter=0.03"])
    with h5py.File(os.path.join(oed, "results.h5")) as h5:
        check_numeric_table(os.path.join(oed, "stages.tsv"), h5["stages"], "oedometer stages.tsv")
    s = pd.read_csv(os.path.join(oed, "series.tsv"), sep="\t", comment="#", float_precision="round_trip")
    n = np.genfromtxt(os.path.join(oed, "series.tsv"), names=True)
    check(list(s.columns)[:3] == ["step", "time", "stage"] and list(n.dtype.names) == list(s.columns),
          "oedometer series.tsv: the same names in pandas and numpy")
    check(np.array_equal(np.column_stack([n[c] for c in n.dtype.names]), s.to_numpy(dtype=float), equal_nan=True)
          and s.shape[0] > 2, f"oedometer series.tsv: the same {s.shape[0]} rows in pandas and numpy")

    # a sweep: runs.tsv, collect.tsv against collect.h5, sensitivity.tsv
    write_lattice_packing(os.path.join(work, "packing.txt"), 4)
    with open(os.path.join(work, "box.toml"), "w") as f:
        f.write(box_config(steps=600, series_interval=100))
    with open(os.path.join(work, "plan.toml"), "w") as f:
        f.write('[sweep]\nconfig = "box.toml"\nname = "box"\njobs = 2\nthreads = 1\nout = "sweep"\n'
                '[sweep.parameters.v]\nkey = "box.wall_speed"\nvalues = [0.02, 0.04, 0.06]\n')
    run([a.grainlab, "sweep", os.path.join(work, "plan.toml"), "--quiet"])
    sweep = os.path.join(work, "sweep")
    runs = pd.read_csv(os.path.join(sweep, "runs.tsv"), sep="\t", comment="#")
    check(list(runs.columns) == ["!THREADS", "description", "key", "v"] and list(runs["v"]) == [0.02, 0.04, 0.06],
          "runs.tsv: columns !THREADS description key v, v = 0.02 0.04 0.06")
    col = pd.read_csv(os.path.join(sweep, "collect.tsv"), sep="\t", comment="#", float_precision="round_trip")
    ncol = np.genfromtxt(os.path.join(sweep, "collect.tsv"), names=True, dtype=None, encoding="utf-8")
    with h5py.File(os.path.join(sweep, "collect.h5")) as h5:
        numeric = h5_strings(h5["table"].attrs["columns"])
        texts = h5_strings(h5["table"].attrs["text_columns"])
        check(list(col.columns) == ["description", "key", "status", "v"] + numeric[2:] and texts[:2] == ["description", "status"],
              "collect.tsv: pandas columns = collect.h5 text and numeric columns")
        for name in numeric:
            want = h5["table"][:, numeric.index(name)]
            if not np.array_equal(col[name].to_numpy(dtype=float), want, equal_nan=True):
                check(False, f"collect.tsv: column {name} = collect.h5")
                break
        else:
            check(True, f"collect.tsv: all {len(numeric)} numeric columns = collect.h5, exactly")
        check(list(col["status"]) == h5_strings(h5["table"].attrs["status"]) == ["finished"] * 3,
              "collect.tsv: status finished x 3")
    check(len(ncol.dtype.names) == col.shape[1] and list(ncol["v"]) == [0.02, 0.04, 0.06]
          and list(ncol["description"]) == list(col["description"]),
          "collect.tsv: numpy.genfromtxt(names=True, dtype=None) reads the same columns")
    run([a.grainlab, "sensitivity", sweep, "--metrics", "final_kinetic_energy"])
    sens = pd.read_csv(os.path.join(sweep, "sensitivity.tsv"), sep="\t", comment="#")
    check(list(sens.columns) == ["metric", "parameter", "slope", "elasticity", "standardized", "r_squared", "runs"]
          and list(sens["runs"]) == [3] and list(sens["parameter"]) == ["v"],
          "sensitivity.tsv: one row, parameter v, 3 runs")

    return check.finish("tables")


if __name__ == "__main__":
    sys.exit(main())
