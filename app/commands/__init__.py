"""CLI subcommands: each module defines register(subparsers, add_common_options)."""
