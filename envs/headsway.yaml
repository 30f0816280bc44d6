# Environment of every workflow rule (snakemake --use-conda); versions pinned.
# Kept consistent with pyproject.toml by tests/test_envs.py.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - numpy=2.4.6
  - scipy=1.17.1
  - statsmodels=0.15.0
  - numba=0.68.1
  - pandas=3.1.2
  - pyyaml=6.0.3
  - ezc3d=1.7.2
  - matplotlib=3.11.2
  - jinja2=3.1.6
  - pip
  - pip:
      - -e ../
