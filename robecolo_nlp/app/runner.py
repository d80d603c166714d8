"""One injectable runner for sweeps: serial, local processes, or a dask cluster.

A sweep is ``runner.map(function, items)`` with a picklable module-level
function; results come back in the order of ``items``.  ``make_runner``
picks the runner by name; ``"dask"`` starts a local cluster
(``distributed.Client(n_workers=...)``) unless it is given a scheduler
``address``.  The environment is read only when asked:
``address=FROM_ENVIRONMENT`` (``"env"``) takes ``$DASK_SCHEDULER_ADDRESS``
(and refuses to start if it is unset), so a sweep scales out to a remote
cluster by one explicit argument — and tests and benchmarks, which never ask,
never send work to whatever that variable names.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor


class SerialRunner:
    name = "serial"

    def map(self, function, items):
        return [function(item) for item in items]

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ProcessRunner(SerialRunner):
    name = "processes"

    def __init__(self, workers=None):
        self.pool = ProcessPoolExecutor(max_workers=workers)

    def map(self, function, items):
        return list(self.pool.map(function, items))

    def close(self):
        self.pool.shutdown()


#: ``DaskRunner(address=FROM_ENVIRONMENT)``: the scheduler named by $DASK_SCHEDULER_ADDRESS
FROM_ENVIRONMENT = "env"
ENV_VARIABLE = "DASK_SCHEDULER_ADDRESS"


def scheduler_address(address):
    """The scheduler to connect to, or None for a local cluster."""
    if address == FROM_ENVIRONMENT:
        value = os.environ.get(ENV_VARIABLE, "").strip()
        if not value:
            from ..errors import SpecError

            raise SpecError(f"runner address 'env': ${ENV_VARIABLE} is not set")
        return value
    return address or None


class DaskRunner(SerialRunner):
    name = "dask"

    def __init__(self, address=None, workers=None, threads_per_worker=1):
        from distributed import Client

        address = scheduler_address(address)
        if address:
            self.client = Client(address)
        else:
            self.client = Client(n_workers=workers, threads_per_worker=threads_per_worker,
                                 processes=True, dashboard_address=None)
        self.address = self.client.scheduler.address

    def map(self, function, items):
        items = list(items)
        futures = self.client.map(function, items, pure=False)
        return self.client.gather(futures)

    def close(self):
        self.client.close()


RUNNERS = {"serial": SerialRunner, "processes": ProcessRunner, "dask": DaskRunner}


def make_runner(name="serial", **options):
    if name not in RUNNERS:
        from ..errors import SpecError

        raise SpecError(f"runner {name!r} is not available; choose one of "
                        f"{', '.join(map(repr, RUNNERS))}")
    return RUNNERS[name](**options)


# --------------------------------------------------------------------------
# sweeps shipped with the library
# --------------------------------------------------------------------------

def topology_case(case):
    """One topology solve (module-level, so any runner can ship it).

    ``case`` = dict(spec_path, lengths (l0, l1, l2, rectangle), k, element_size,
    solver, e_std (optional: a material sweep)).  Returns a small dict.
    """
    from dataclasses import replace

    from ..solvers.config import load_solver_config
    from ..spec import load_spec
    from ..topology.inputs import with_element_size
    from ..topology.robot import Lengths
    from ..topology.solve import solve_topology
    from ..topology.targets import in_plane_max_ud

    spec = with_element_size(load_spec(case.get("spec_path")), case["element_size"])
    if "e_std" in case:
        spec = replace(spec, material=replace(spec.material, E_std_Pa=case["e_std"]))
    l0, l1, l2, rect = case["lengths"]
    res = solve_topology(spec, Lengths(l0, l1, l2, rect), case["k"],
                         load_solver_config(case["solver"]), log=lambda *a: None)
    return {"k": case["k"], "e_std": spec.material.E_std_Pa, "zz1R_kgm2": res.zz1R_kgm2,
            "zz1_kgm2": res.zz1_kgm2, "satisfied": res.verification["satisfied"],
            "max_ud_m": in_plane_max_ud(res.verification)}


def topology_solve(case):
    """One independent (cold) topology solve for any runner: ``case`` = dict(inputs, lengths,
    k, solver) with a ``TopologyInputs`` (or a Spec), Lengths and SolverConfig.  Returns the
    TopologyResult, part included, with its final design (``warm_start``: the monotone pass
    restarts from it)."""
    from ..topology.solve import solve_topology

    return solve_topology(case["inputs"], case["lengths"], case["k"], case["solver"],
                          log=lambda *a: None)


def solve_k_independently(runner, spec, lengths, k_values, solver_config, model=None,
                          log=lambda *a: None):
    """The k values as independent cold solves through ``runner``, results in k order; then,
    with ``topology.monotone_k``, the monotone pass here, on ``model`` (``topology.sweep``:
    a lower k heavier than a higher one is solved again from the higher k's final design)."""
    from ..topology.inputs import TopologyInputs

    inputs = TopologyInputs.of(spec)
    if inputs.link.thickness_candidates_m:
        from ..errors import SpecError

        raise SpecError("link.thickness_m: a list of candidates is solved as warm-started "
                        "sweeps, one per thickness; run it without a runner")
    results = list(runner.map(topology_solve, [{"inputs": inputs, "lengths": lengths, "k": k,
                                                "solver": solver_config} for k in k_values]))
    name = getattr(runner, "name", type(runner).__name__)
    for res in results:
        res.extra["sweep"] = {"pass": f"independent ({name} runner)", "warm_from": None}
    if not inputs.topology.monotone_k:
        return results
    from ..topology.sweep import monotone_pass

    model = model or inputs.link_model(lengths.l1)
    return monotone_pass(results, list(k_values), inputs, lengths, solver_config, model, log)


def runner_from_options(name, scheduler=None):
    """A runner for the command line's --runner / --scheduler (None: no runner)."""
    if name is None:
        if scheduler:
            from ..errors import SpecError

            raise SpecError("--scheduler needs --runner dask")
        return None
    if name == "dask":
        return make_runner("dask", address=scheduler)
    if scheduler:
        from ..errors import SpecError

        raise SpecError(f"--scheduler is only for --runner dask, not {name!r}")
    return make_runner(name)


def lengths_start(case):
    """One start of the link-length problem (a multi-start sweep)."""
    from ..lengths import constraints as cons
    from ..lengths.solve import solve_from
    from ..solvers.config import load_solver_config
    from ..spec import LengthDesign, load_spec

    spec = load_spec(case.get("spec_path"))
    params = cons.ModelParameters.from_spec(spec)
    res = solve_from(spec, params, load_solver_config(case["solver"]),
                     LengthDesign.from_dict(case["start"]), log=lambda *a: None)
    return {"footprint_m2": res.footprint_m2, "success": res.success,
            "status": res.solver["status"], "design": res.design.to_dict()}
