# Aggregation, figures, MLflow set-up and config files (polars, duckdb, matplotlib, mlflow);
# the same package, since softarm report reads the lake through softarm.lake.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - --editable ..
