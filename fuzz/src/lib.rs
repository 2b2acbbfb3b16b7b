//! The fuzz targets are the tests in `tests/` (see `docs/reliability.md`).
