"""Tiny reader for LAMMPS 'dump custom' text files (used by the scripts here)."""


def read_dump(path):
    """Yield (step, box, cols, rows) per snapshot; rows = list of float lists."""
    with open(path) as fh:
        while True:
            line = fh.readline()
            if not line:
                return
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            step = int(fh.readline())
            fh.readline()
            n = int(fh.readline())
            fh.readline()
            box = [tuple(float(t) for t in fh.readline().split()[:2]) for _ in range(3)]
            cols = fh.readline().split()[2:]
            rows = [[float(t) for t in fh.readline().split()] for _ in range(n)]
            yield step, box, cols, rows
