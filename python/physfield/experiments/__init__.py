"""The experiments: every controller on the same held-out seeds, each writing its tables and
figures atomically. ``shapes`` (the paper's response shapes), ``failures``, ``maps``,
``rooms`` and ``comms`` are the shipped ones; ``runner`` runs an experiment file
(``physfield experiment run FILE.toml``)."""
