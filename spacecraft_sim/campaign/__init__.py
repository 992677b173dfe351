"""Campaigns: many deployments of one base scenario with dispersed parameters, on Dask.

``spec`` (the spec file, its validation and its expansion into runs), ``metrics`` (one run
and its row of metrics), ``table`` (the Parquet table: one part file per finished run,
resumable by configuration hash), ``execute`` (the Dask client, the worker warm-up and the
loop over finished runs), ``report`` (the campaign report) and ``figures`` (its PNGs; the
only module here that imports matplotlib), ``compare`` (campaign runs paired with the
studies' runs of the same physics, and the digits results.md prints). ``command`` is the
``campaign`` and ``campaign-report`` subcommands. See docs/campaign.md.
"""
