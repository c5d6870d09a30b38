#!/usr/bin/env python3
"""Validates plan files against missions/plan.schema.json (Draft 2020-12, python3-jsonschema):
the plans `gannet plan import` writes must be plans any schema-aware tool accepts.
Usage: validate_plan.py SCHEMA PLAN... ; prints each violation, exits 1 if any."""
import json
import sys

import jsonschema

schema = json.load(open(sys.argv[1], encoding="utf-8"))
validator = jsonschema.Draft202012Validator(schema)
failed = 0
for path in sys.argv[2:]:
    for e in validator.iter_errors(json.load(open(path, encoding="utf-8"))):
        print(f"{path}: /{'/'.join(map(str, e.path))}: {e.message}")
        failed += 1
print(f"{len(sys.argv) - 2} plans, {failed} violations")
sys.exit(1 if failed else 0)
