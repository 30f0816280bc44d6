"""The figures of the report, drawn with matplotlib (ARCHITECTURE.md, "The layers")."""
