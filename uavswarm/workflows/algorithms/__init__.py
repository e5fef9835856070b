"""One module per algorithm: ``Params`` (its dataclass, mirrored by ``conf/algo/<name>.yaml``),
``train(run, run_dir, log) -> dict`` and ``plan(ctx) -> {row name: Plan}``; see uavswarm.workflows.registry."""
