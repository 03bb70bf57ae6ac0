"""Regenerate reference_inputs/<engine>/<benchmark>/ from each benchmark's default case.

    .venv/bin/python scripts/make_reference_inputs.py      (or: make reference-inputs)
"""

from fiberdem.engines import liggghts, yade

if __name__ == "__main__":
    for engine in (liggghts, yade):
        for path in engine.write_reference_inputs():
            print(path)
