"""Reading grainlab's output tables (series.tsv, stages.tsv, ...) in the scripts: docs/config.md "Output tables".

A table is one names line (tab-separated; older files start it with '# '), then '#' comment lines (units, sign
convention) and rows of numbers. read_table returns {column name: [values]}; pandas users need none of this:
pandas.read_csv(path, sep="\\t", comment="#") reads the same files.
"""
import os


def read_table(path):
    """Columns of a table file, or of RUN_DIR/series.tsv when path is a run directory."""
    if os.path.isdir(path):
        path = os.path.join(path, "series.tsv")
    with open(path) as f:
        names = f.readline().lstrip("#").split()
        rows = [[float(x) for x in line.split()] for line in f if line.strip() and not line.startswith("#")]
    for k, row in enumerate(rows):
        if len(row) != len(names):
            raise ValueError(f"{path}: row {k + 1} has {len(row)} values for {len(names)} columns")
    return {n: [r[k] for r in rows] for k, n in enumerate(names)}
