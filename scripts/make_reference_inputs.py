"""Regenerate reference_inputs/<engine>/<benchmark>/ from each benchmark's default case.

    .venv/bin/python scripts/make_reference_inputs.py      (or: make reference-inputs)
"""

from fiberdem.benchmarks import write_reference_inputs

if __name__ == "__main__":
    for engine in ("liggghts", "yade"):
        for path in write_reference_inputs(engine):
            print(path)
