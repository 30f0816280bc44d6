"""The experiment layer: the PRTS stimulus and frequency response functions
(ARCHITECTURE.md, "The layers")."""
