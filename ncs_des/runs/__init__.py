"""Running scenarios: ``build`` assembles and runs one seeded replicate,
``runner`` runs every replicate of a scenario (in parallel processes with
``jobs > 1``) into one history file, ``bench`` times the loop."""
