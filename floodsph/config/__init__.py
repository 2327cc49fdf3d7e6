"""Case-file schema and loading: strict TOML validation with command-line overrides."""
