#!/usr/bin/python3
"""Every shipped example plan conforms to missions/plan.schema.json, and the schema rejects
obviously broken plans (so the check can fail)."""
import glob, json, sys, copy
import jsonschema

root = sys.argv[1]
schema = json.load(open(f"{root}/missions/plan.schema.json"))
jsonschema.Draft202012Validator.check_schema(schema)
validator = jsonschema.Draft202012Validator(schema)
examples = sorted(glob.glob(f"{root}/missions/examples/*.json"))
assert len(examples) >= 4, examples
failed = 0
for path in examples:
    plan = json.load(open(path))
    errors = list(validator.iter_errors(plan))
    for e in errors:
        print(f"{path}: /{'/'.join(map(str, e.path))}: {e.message}")
    failed += bool(errors)
    broken = copy.deepcopy(plan)
    broken["steps"][0]["colour"] = "red"
    if validator.is_valid(broken):
        print(f"{path}: schema accepted an unknown step field"); failed += 1
    broken = copy.deepcopy(plan)
    del broken["vehicle"]
    if validator.is_valid(broken):
        print(f"{path}: schema accepted a plan without vehicle"); failed += 1
print(f"{len(examples) - failed} passed, {failed} failed")
sys.exit(1 if failed else 0)
