"""The statistics layer: per-trial statistics and their tables, model-free FRF statistics,
population values by partial pooling (ARCHITECTURE.md, "The layers")."""
