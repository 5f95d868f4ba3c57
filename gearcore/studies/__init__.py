"""Studies: many runs of the model put together to answer a question.

- `paper`: the measures of the paper's claims (docs/paper.md); `render`: its
  figures as PNG images;
- `sweep`: grids and Monte Carlo over parameters, local or on Dask; `table`: their
  Parquet storage; `dataset`: a labelled fault dataset for classifiers;
- `iso6336`: the ISO 6336-1 dynamic factor beside the model's;
- `lessons`: the guided lessons (data/lessons.yaml) and their checker.

Imports the model, the diagnostics and the plots; nothing below imports it.
"""
