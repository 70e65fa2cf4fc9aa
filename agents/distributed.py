"""Scale-out on Ray: the maps of the sweeps and evaluations, and the workers' set-up.

The core package never imports Ray; this module imports it only when asked for a Ray executor
(``pip install "ev-srm-env[ray]"``). An *executor* is named as on the command lines:

* ``local``: the builtin ``map`` (serial, in this process);
* ``ray``: a local Ray started by this process on 127.0.0.1 (stopped when done);
* ``ray:ADDRESS``: the Ray cluster at ADDRESS (``ray:auto`` for the one this node belongs to,
  ``ray:ray://head:10001`` through Ray Client).

:func:`executor` gives a map with the builtin's signature, which
:func:`ev_srm_env.steady_state.build_control_tables_many` and
:func:`agents.evaluate.evaluate_many` take; the results are those of the serial path (the tests
check it to the bit). Each Ray task asks for one CPU and runs with one numba thread and one
OpenMP/torch thread (:func:`runtime_env`), and :func:`warm_nodes` fills the numba cache once on
every node before the work starts, so that no worker spends its first task compiling.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

EXECUTORS = "local, ray or ray:ADDRESS"
"""How an executor is written (``--executor``)."""
CODE_EXCLUDES = ["__pycache__", "*.pyc", "*.nbi", "*.nbc"]
"""What a shipped package leaves out: bytecode and numba's cache files, which change whenever
Python or numba writes them and so would change Ray's hash of the package (a new upload)."""


def parse_executor(text: str) -> tuple[str, str | None]:
    """``("local", None)``, ``("ray", None)`` (a local Ray) or ``("ray", ADDRESS)`` from the
    ``--executor`` text; ValueError naming it otherwise."""
    kind, sep, address = text.strip().partition(":")
    kind = kind.lower()
    if kind == "local" and not sep:
        return "local", None
    if kind == "ray" and (not sep or address):
        return "ray", address or None
    raise ValueError(f"executor: {EXECUTORS}, got {text!r}")


def runtime_env(ship_code: bool = False) -> dict[str, Any]:
    """Ray's runtime environment for this project's workers: one numba, OpenMP and MKL thread
    per 1-CPU task, the driver's ``NUMBA_CACHE_DIR`` if it has one (the nodes' shared cache),
    and with ``ship_code`` the two packages uploaded without :data:`CODE_EXCLUDES` (for nodes
    that do not have the wheel installed; installing it on every node is the better way)."""
    env_vars = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if os.environ.get("NUMBA_CACHE_DIR"):
        env_vars["NUMBA_CACHE_DIR"] = os.environ["NUMBA_CACHE_DIR"]
    env: dict[str, Any] = {"env_vars": env_vars}
    if ship_code:
        import agents
        import ev_srm_env

        env["py_modules"] = [str(Path(str(m.__file__)).parent) for m in (ev_srm_env, agents)]
        env["excludes"] = list(CODE_EXCLUDES)
    return env


def start(address: str | None = None, num_cpus: int | None = None,
          ship_code: bool = False) -> None:
    """``ray.init``: a local Ray bound to 127.0.0.1 (``num_cpus`` CPUs, by default all) when
    ``address`` is None, else a connection to the cluster at ``address``; both with
    :func:`runtime_env`. No dashboard is started."""
    import ray

    if ray.is_initialized():
        raise RuntimeError("Ray is already initialised in this process; call "
                           "agents.distributed.stop() first")
    if address is None:
        ray.init(num_cpus=num_cpus, include_dashboard=False, _node_ip_address="127.0.0.1",
                 runtime_env=runtime_env(ship_code), logging_level=logging.ERROR,
                 log_to_driver=False)
    else:
        if num_cpus is not None:
            raise ValueError("num_cpus applies to a local Ray only: a cluster has its own")
        ray.init(address=address, runtime_env=runtime_env(ship_code),
                 logging_level=logging.ERROR)


def stop() -> None:
    """``ray.shutdown()`` (a local Ray's processes end with it)."""
    import ray

    ray.shutdown()


def _warm(_: int) -> dict[str, Any]:
    """:func:`ev_srm_env.warmup` on the node this task runs on."""
    import socket

    from ev_srm_env import warmup

    return {"node": socket.gethostname(), "seconds": warmup()}


def warm_nodes() -> list[dict[str, Any]]:
    """:func:`ev_srm_env.warmup` once on every alive node of the Ray this process is connected
    to (a task pinned to each), so the workers load compiled kernels instead of compiling.
    Returns each node's ``{"node", "seconds"}``."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    task = ray.remote(num_cpus=1)(_warm)
    refs = [task.options(scheduling_strategy=NodeAffinitySchedulingStrategy(
        node["NodeID"], soft=False)).remote(n) for n, node in enumerate(ray.nodes())
        if node["Alive"]]
    return list(ray.get(refs))


def ray_map(fn: Callable, *iterables) -> list:
    """The builtin ``map``'s signature over Ray tasks (one CPU each): ``fn`` applied to the
    items in parallel, the results in order, as a list. Ray must be initialised
    (:func:`start`)."""
    import ray

    task = ray.remote(num_cpus=1)(fn)
    return list(ray.get([task.remote(*args) for args in zip(*iterables, strict=True)]))


@contextlib.contextmanager
def executor(text: str = "local", num_cpus: int | None = None,
             ship_code: bool = False) -> Iterator[Callable]:
    """The map of the executor ``text`` (:func:`parse_executor`), for a ``with`` block: the
    builtin for ``local``; for ``ray`` and ``ray:ADDRESS`` :func:`ray_map`, with Ray started
    (:func:`start`), every node warmed (:func:`warm_nodes`), and stopped at the end."""
    kind, address = parse_executor(text)
    if kind == "local":
        yield map
        return
    try:
        import ray  # noqa: F401
    except ImportError:
        raise ValueError('executor: Ray is not installed (pip install "ev-srm-env[ray]")') \
            from None
    start(address, num_cpus, ship_code)
    try:
        warm_nodes()
        yield ray_map
    finally:
        stop()
