"""The data layer: raw recordings to segment angles aligned to the stimulus
(ARCHITECTURE.md, "The layers")."""
