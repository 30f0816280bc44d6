"""The numerics layer: numpy-only tools, optimisers, the compiled simulator kernel and
forked worker processes (ARCHITECTURE.md, "The layers")."""
