"""Running scenarios: ``build`` assembles one seeded replicate and runs it
(``run_replicate``, the one driver of a replicate), ``keeper`` records one
into a partial history, ``runner`` runs every replicate of a scenario (in
parallel processes with ``jobs > 1``, ``pool``) into one history file, after
``validation`` and ``output`` checked it once; ``resume``, ``prepare`` and
``finish`` hold what ``--resume`` finds, the partial folder and its packing;
``bench`` times the loop."""
