"""The paper's studies: catalogue, runner, metrics, verdicts, report and figures (the
only layer that imports matplotlib)."""
