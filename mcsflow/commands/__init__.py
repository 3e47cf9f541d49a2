"""CLI subcommands: each module defines ``register(app)`` and keeps heavy imports inside it."""

COMMANDS: tuple[str, ...] = (
    "check",
    "composition",
    "generate",
    "run",
    "analyse",
    "report",
    "status",
    "ensemble",
    "calibrate",
    "bench",
)
