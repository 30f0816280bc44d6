"""One module per workflow rule, named after it, each with one function of that name: paths
in, outputs written atomically (see the package docstring of :mod:`headsway.adapters`)."""
