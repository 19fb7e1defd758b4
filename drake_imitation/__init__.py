"""drake_imitation."""
