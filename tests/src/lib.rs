//! Helpers for the integration tests: locating binaries, hermetic namespaces.
