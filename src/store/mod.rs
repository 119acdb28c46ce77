//! Storage: the SQLite database (sqlx, WAL, migrations in `migrations/`) and the material bytes,
//! content-addressed by sha256.
//!
//! Owns: SQL and files in the data directory. Must not touch: fitting internals, HTTP.
