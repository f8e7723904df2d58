"""Data in and out: the pinned, checksummed external data and ``load_field``
(:mod:`~magnav.io.datasets`, registry ``registry.txt``), the lab log schema
(:mod:`~magnav.io.logs`) and the resumable Parquet store of a sweep (:mod:`~magnav.io.store`)."""
