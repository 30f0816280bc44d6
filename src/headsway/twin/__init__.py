"""The digital twin: synthetic sway and cohorts with ground truth, and the recovery refits
(ARCHITECTURE.md, "The layers")."""
