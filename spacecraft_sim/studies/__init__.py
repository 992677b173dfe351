"""The paper's studies: ``catalog`` (the studies as data), ``runner`` (simulating their runs),
``metrics`` and ``verdicts`` (numbers and the paper's conclusions from the histories),
``report`` (results.md), ``figures`` (the only module that imports matplotlib), ``command``
(the ``study`` subcommand) and ``bag_plot`` (the ``plot`` subcommand)."""
