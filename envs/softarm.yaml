# Every rule's environment (training, evaluation, tables, figures, MLflow set-up): the softarm
# package from this checkout, with its dependencies from pyproject.toml.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --editable ..
