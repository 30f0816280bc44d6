"""The adapters: the config as settings objects, one function per workflow rule, the
``headsway`` command and the stage server (ARCHITECTURE.md, "The layers")."""
