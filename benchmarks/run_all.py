"""Run every benchmark in this folder (``make bench``); names filter, e.g.
``python benchmarks/run_all.py montecarlo``."""
import importlib.util
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent


def main():
    for path in sorted(HERE.glob("bench_*.py")):
        if len(sys.argv) > 1 and not any(k in path.stem for k in sys.argv[1:]):
            continue
        print(f"== {path.stem}", flush=True)
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        mod.main()


if __name__ == "__main__":  # dask's worker processes re-import this file
    main()
