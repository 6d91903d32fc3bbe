from synstand.cli import run

run()
