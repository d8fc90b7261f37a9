# Training, evaluation and rendering (torch, PyElastica, numba); softarm from this checkout.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --editable ..
