"""The formats layer: every file format's one writer and one reader, names and ids,
atomic writes, code and data hashes (ARCHITECTURE.md, "The layers")."""
