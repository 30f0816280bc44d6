"""headsway: head sway during support-surface tilt, from markers to a fitted DEC neck model.

The package holds the science (Lippi, Maurer and Kammermeier, "A Dynamic Computational
Model of Head Sway Responses in Human Upright Stance Postural Control During Support
Surface Tilt"); the Snakemake workflow only calls it.  Modules, lowest layer first:

``stimulus``    PRTS generator, profiles, stimulated frequencies and bands
``frf``         frequency response functions against the PRTS
``model``       anthropometrics, neck parameters, model variants
``simulation``  time-domain and frequency-domain simulators, stability
``fitting``     per-trial fits and local identifiability
``synthetic``   a digital twin of the experiment (whole-body and head sway)
``io``          readers and writers of the interchange formats
``cli``         the ``headsway`` command

Importing the package imports nothing heavy; submodules load what they need.
"""

__version__ = "0.1.0"
