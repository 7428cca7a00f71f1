#!/usr/bin/python3
"""GrainLearning round trip (docs/grainlearning.md): a parameter table as GrainLearning writes it drives a
`grainlab sweep`; `grainlab collect --sim` must then leave exactly what GrainLearning's IODynamicSystem reads.

GrainLearning is not packaged for Debian, so its reader is reproduced below from its own source, GrainLearning
2.0.5, commit fcbf493c1543ce941e1150c0007ca3a85f10b03c (github.com/GrainLearning/grainLearning, 2026-01-20):
grainlearning/tools.py write_to_table, write_dict_to_file, get_keys_and_data and grainlearning/dynamic_systems.py
IODynamicSystem.get_obs_data, load_param_data, get_sim_data_files, load_sim_data, with only `self` turned into
arguments. When the real package is importable it is used instead (the same calls).

Usage: grainlearning_layout.py --grainlab BIN --work DIR     (exit 0 pass, 1 fail)
"""
import math
import os
import sys
from glob import glob

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from script_support import Checks, arguments, box_config, run, write_lattice_packing  # noqa: E402

try:
    import numpy as np
    import pandas as pd
except ImportError as e:  # exit 77: ctest reports a skip, not a pass
    print(f"SKIP: {e}; scripts/install-deps.sh installs python3-numpy, python3-pandas and python3-h5py")
    sys.exit(77)


# ---- GrainLearning 2.0.5, grainlearning/tools.py (verbatim but for the output folder argument)

def write_to_table(sim_name, table, names, curr_iter=0, threads=8, folder=None):
    table_file_name = f'{folder or os.getcwd()}/{sim_name}_Iter{curr_iter}_Samples.txt'
    with open(table_file_name, 'w') as f_out:
        num, dim = table.shape
        mag = math.floor(math.log(num, 10)) + 1
        f_out.write(' '.join(['!OMP_NUM_THREADS', 'description', 'key'] + names + ['\n']))
        for j in range(num):
            description = f'{sim_name}_Iter' + str(curr_iter) + '_Sample' + str(j).zfill(mag)
            f_out.write(' '.join(
                [f'{threads:2d}'] + [description] +
                [f'{j:9d}'] + [f'{table[j][i]:20.10e}' for i in range(dim)] + ['\n']))
    return table_file_name


def get_keys_and_data(file_name: str, delimiters=None):
    if delimiters is None:
        delimiters = ['\t', ' ', ',']
    data = np.genfromtxt(file_name, ndmin=2)
    with open(file_name, 'r') as f_open:
        first_line = f_open.read().splitlines()[0]
        for d in delimiters:
            keys = first_line.split(d)
            if '#' in keys:
                keys.remove('#')
            keys = list(filter(None, keys))
            if len(keys) == data.shape[1]:
                break
    keys_and_data = {}
    for key in keys:
        if '#' in key:
            key_no_hash = key.split(' ')[-1]
        else:
            key_no_hash = key
        keys_and_data[key_no_hash] = data[:, keys.index(key)]
    return keys_and_data


def write_dict_to_file(data, file_name):
    with open(file_name, 'w') as f:
        keys = data.keys()
        f.write('# ' + ' '.join(keys) + '\n')
        if isinstance(data[list(keys)[0]], list):
            num = len(data[list(keys)[0]])
            for i in range(num):
                f.write(' '.join([str(data[key][i]) for key in keys]) + '\n')
        else:
            f.write(' '.join([str(data[key]) for key in keys]) + '\n')


# ---- GrainLearning 2.0.5, grainlearning/dynamic_systems.py, IODynamicSystem (sim_data_file_ext = '.txt')

class IOSystem:
    def __init__(self, sim_name, sim_data_dir, obs_data_file, obs_names, ctrl_name, param_names, curr_iter=0,
                 param_data_file='', num_samples=None):
        self.sim_name, self.sim_data_dir, self.sim_data_file_ext = sim_name, sim_data_dir, '.txt'
        self.obs_data_file, self.obs_names, self.ctrl_name = obs_data_file, obs_names, ctrl_name
        self.param_names, self.num_params = param_names, len(param_names)
        self.curr_iter, self.param_data_file, self.num_samples = curr_iter, param_data_file, num_samples
        self.get_obs_data()

    def get_obs_data(self):
        keys_and_data = get_keys_and_data(self.obs_data_file)
        self.ctrl_data = keys_and_data.pop(self.ctrl_name)
        self.num_steps = len(self.ctrl_data)
        self.num_obs = len(self.obs_names)
        keys_and_data = {key: keys_and_data[key] for key in self.obs_names}
        self.obs_data = np.zeros([self.num_obs, self.num_steps])
        for i, key in enumerate(self.obs_names):
            self.obs_data[i, :] = keys_and_data[key]

    def get_sim_data_files(self):
        files = glob(self.sim_data_dir + f'/iter{self.curr_iter}/{self.sim_name}*_sim*{self.sim_data_file_ext}')
        self.sim_data_files = sorted(files, key=lambda x: int(x.split('_Sample')[-1].split('_sim')[0]))
        if len(self.sim_data_files) != self.num_samples:
            raise RuntimeError(f'Number of simulation data files found ({len(self.sim_data_files)}) does not match '
                               f'the expected number of samples ({self.num_samples})')

    def load_sim_data(self):
        length = self.num_samples
        param_data = self.param_data
        self.sim_data = np.zeros([length, self.num_obs, self.num_steps])
        for i, sim_data_file in enumerate(self.sim_data_files):
            data = get_keys_and_data(sim_data_file)
            param_data_per_sample = get_keys_and_data(sim_data_file.split('_sim')[0] + f'_param{self.sim_data_file_ext}')
            for key in self.param_names:
                data[key] = param_data_per_sample[key][0]
            for j, key in enumerate(self.obs_names):
                self.sim_data[i, j, :] = data[key]
            params = np.array([data[key] for key in self.param_names])
            np.testing.assert_allclose(params, param_data[i, :], rtol=1e-5)

    def load_param_data(self):
        files = glob(self.sim_data_dir + f'/iter{self.curr_iter}/{self.sim_name}*_Sample*_param*{self.sim_data_file_ext}')
        if os.path.exists(self.param_data_file):
            self.param_data = np.genfromtxt(self.param_data_file, comments='!')[:, -self.num_params:]
            self.num_samples = self.param_data.shape[0]
        if os.path.exists(self.param_data_file) is False or len(files) != self.num_samples:
            self.num_samples = len(files)
            if self.num_samples != 0:
                self.sim_data_files = sorted(files, key=lambda x: int(x.split('_Sample')[-1].split('_param')[0]))
                self.param_data = np.zeros([self.num_samples, self.num_params])
                for i, sim_data_file in enumerate(self.sim_data_files):
                    data = get_keys_and_data(sim_data_file)
                    params = [data[key][0] for key in self.param_names]
                    self.param_data[i, :] = params
            else:
                raise RuntimeError(f'No data found for iteration {self.curr_iter}')


def make_system(**kw):
    """GrainLearning's own IODynamicSystem when installed, else the reproduction above."""
    try:
        from grainlearning.dynamic_systems import IODynamicSystem
    except ImportError:
        return IOSystem(**kw)
    n = len(kw["param_names"])
    return IODynamicSystem(sim_name=kw["sim_name"], sim_data_dir=kw["sim_data_dir"], sim_data_file_ext='.txt',
                           obs_data_file=kw["obs_data_file"], obs_names=kw["obs_names"], ctrl_name=kw["ctrl_name"],
                           num_samples=kw.get("num_samples"), param_min=[0] * n, param_max=[1] * n,
                           param_names=kw["param_names"], curr_iter=kw.get("curr_iter", 0),
                           param_data_file=kw.get("param_data_file", ''))


# ---- the round trip

def main():
    a = arguments()
    work = a.work
    write_lattice_packing(os.path.join(work, "packing.txt"), 6)
    with open(os.path.join(work, "box.toml"), "w") as f:
        f.write(box_config(steps=1500, series_interval=50))

    # 1. GrainLearning's first iteration: three samples of (friction, wall speed), its own table writer.
    names = ["mu", "v"]
    samples = np.array([[0.3, 0.03], [0.45, 0.05], [0.6, 0.04]])
    table = write_to_table("box", samples, names, curr_iter=0, threads=1, folder=work)
    with open(os.path.join(work, "plan.toml"), "w") as f:
        f.write(f'[sweep]\nconfig = "box.toml"\ndesign = "table"\ntable = "{os.path.basename(table)}"\n'
                'jobs = 2\nthreads = 1\nout = "sweep"\n'
                '[sweep.parameters.mu]\nkey = "contact.ball_ball.friction"\n'
                '[sweep.parameters.v]\nkey = "box.wall_speed"\n')
    run([a.grainlab, "sweep", os.path.join(work, "plan.toml"), "--quiet"])

    # 2. An observation file as GrainLearning writes one (write_dict_to_file), control points in time.
    sweep = os.path.join(work, "sweep")
    series = [pd.read_csv(os.path.join(sweep, "runs", f"box_Iter0_Sample{j}", "series.tsv"), sep="\t", comment="#")
              for j in range(3)]
    t_end = min(s["time"].iloc[-1] for s in series)
    ctrl = [t_end * k / 8 for k in range(1, 8)]  # inside every run; str() in the file reads back exactly
    obs = os.path.join(work, "obs_data.txt")
    write_dict_to_file({"time": ctrl, "Z": [4.0] * len(ctrl), "kinetic_energy": [0.0] * len(ctrl)}, obs)

    sim_dir = os.path.join(work, "sim_data")
    run([a.grainlab, "collect", sweep, "--sim", "Z,kinetic_energy", "--obs", obs, "--ctrl", "time",
         "--sim-dir", sim_dir])

    # 3. GrainLearning's loading step, with the parameter table and without it (recovered from the files).
    check = Checks()
    expected_files = sorted(f"box_Iter0_Sample{j}_{kind}.txt" for j in range(3) for kind in ("sim", "param"))
    listed = sorted(os.listdir(os.path.join(sim_dir, "iter0")))
    check(listed == sorted(expected_files + ["box_Iter0_Samples.txt"]), f"iter0/ holds {listed}")
    with open(table) as f1, open(os.path.join(sim_dir, "iter0", "box_Iter0_Samples.txt")) as f2:
        a_rows = np.genfromtxt(f1, comments='!', dtype=None, encoding=None)
        b_rows = np.genfromtxt(f2, comments='!', dtype=None, encoding=None)
    check([tuple(r)[1:3] for r in a_rows] == [tuple(r)[1:3] for r in b_rows],
          "the parameter table names and keys the samples as GrainLearning's own")
    for param_file in (os.path.join(sim_dir, "iter0", "box_Iter0_Samples.txt"), ""):
        system = make_system(sim_name="box", sim_data_dir=sim_dir, obs_data_file=obs, obs_names=["Z", "kinetic_energy"],
                             ctrl_name="time", param_names=names, curr_iter=0, param_data_file=param_file,
                             num_samples=3)
        system.load_param_data()
        system.get_sim_data_files()
        system.load_sim_data()
        label = "with the parameter table" if param_file else "from the _param files alone"
        check(system.num_samples == 3, f"{label}: 3 samples")
        check(np.allclose(system.param_data, samples, rtol=1e-12), f"{label}: parameters {system.param_data.tolist()}")
        check(system.sim_data.shape == (3, 2, len(ctrl)), f"{label}: sim_data shape {system.sim_data.shape}")
        for j in range(3):
            for k, col in enumerate(["Z", "kinetic_energy"]):
                want = np.interp(ctrl, series[j]["time"], series[j][col])
                check(np.allclose(system.sim_data[j, k], want, rtol=1e-12, atol=0),
                      f"{label}: sample {j} {col} at the control points = series.tsv interpolated")
    # the sample values must differ, or the check above could not tell the samples apart
    check(not np.allclose(system.sim_data[0, 0], system.sim_data[2, 0]), "the samples' Z curves differ")
    return check.finish("GrainLearning layout")


if __name__ == "__main__":
    sys.exit(main())
