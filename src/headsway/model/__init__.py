"""The model layer: parameters and variants, the delayed loop's stability, its
simulators, the weighted least-squares fit of one trial and its intervals
(ARCHITECTURE.md, "The layers")."""
