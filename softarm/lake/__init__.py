"""The results lake: hive-partitioned Parquet tables of evaluations and training runs."""
