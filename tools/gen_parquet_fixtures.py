"""Writes fixtures/parquet/: Parquet files of other writers, for the table
reader's tests (tests/it/acquire.rs, parquet_of_other_writers).

Run once with pyarrow 27.0.0 and polars 2.2.0 (pip install pyarrow polars);
the files are committed. Every value is exact in binary: row i holds
t = i/4, x = i/8 (float32), count = i*i (int64), phase cycling
stick, slip+, slip- and y = i/2 with a null at row 2.
"""
import pyarrow as pa
import pyarrow.parquet as pq
import polars as pl
import os

os.chdir(os.path.join(os.path.dirname(__file__), "..", "fixtures", "parquet"))

n = 250
phases = ["stick", "slip+", "slip-"]
t = [i / 4 for i in range(n)]
table = pa.table({
    "t": pa.array(t, pa.float64()),
    "x": pa.array([i / 8 for i in range(n)], pa.float32()),
    "count": pa.array([i * i for i in range(n)], pa.int64()),
    "phase": pa.array([phases[i % 3] for i in range(n)], pa.string()),
    "y": pa.array([None if i == 2 else i / 2 for i in range(n)], pa.float64()),
})
# pandas' and pyarrow's defaults: snappy, dictionary pages, one row group.
pq.write_table(table, "pyarrow_snappy.parquet")
# Several row groups of 100 rows, gzip, data pages v2.
pq.write_table(table.drop_columns(["y"]), "pyarrow_gzip_groups.parquet",
               compression="gzip", row_group_size=100, data_page_version="2.0")
# LZ4 (raw) without dictionaries.
pq.write_table(table.drop_columns(["y"]), "pyarrow_lz4.parquet",
               compression="lz4", use_dictionary=False)
# polars' default: zstd.
pl.DataFrame({"t": t, "phase": [phases[i % 3] for i in range(n)]}).write_parquet(
    "polars_zstd.parquet")
