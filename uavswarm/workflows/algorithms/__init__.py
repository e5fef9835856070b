"""One module per algorithm: ``Params`` (its dataclass: what ``algo=<name>`` composes),
``train(run, run_dir, log) -> dict`` and ``plan(ctx) -> {row name: Plan}``; see uavswarm.workflows.registry."""
