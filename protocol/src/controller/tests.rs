//! Tests of the controller settings: validation, presets, and the commented defaults file.
