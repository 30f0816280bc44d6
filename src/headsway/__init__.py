"""headsway: head sway during support-surface tilt, from markers to a fitted DEC neck model.

The package holds the science (Lippi, Maurer and Kammermeier, "A Dynamic Computational
Model of Head Sway Responses in Human Upright Stance Postural Control During Support
Surface Tilt"); the Snakemake workflow only calls it.  Its subpackages are layers, lowest
first: ``formats``, ``numerics``, ``experiment``, ``model``, ``data``, ``twin``,
``statistics``, ``figures`` and ``report``, ``adapters``; a module imports only from its
own layer and those below.  ARCHITECTURE.md (in the repository) is the map: what each
module owns, how a workflow rule reaches the science, where a new thing goes.

Importing the package imports nothing heavy; submodules load what they need.
"""

__version__ = "0.1.0"
