"""One module per `hoap3-walk` verb: `add_arguments(parser)` and `run(args) -> int`."""
