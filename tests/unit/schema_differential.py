#!/usr/bin/env python3
"""Differential test of engine/schema.c against an independent JSON Schema
2020-12 implementation (python-jsonschema): mutates the example scenes in
schema/examples/ (deleted, misspelt and retyped fields, scaled numbers) and
requires both validators to give the same verdict on every document. It also
prints, for the mutants the C validator refuses, its first pointer and detail
for a look at the messages (--show N).

usage: schema_differential.py SCHEMA_LINES_BIN SCHEMA_DIR [--seed S] [--count N] [--show N]
                              [--ref result.schema.json]
With --ref, the documents are schema/examples/results/ mutated and checked
against that schema instead of the scene schema.
Exit status 0 if all verdicts agree, 1 otherwise, 77 if jsonschema is missing."""
import argparse
import copy
import glob
import json
import os
import random
import subprocess
import sys

try:
    import jsonschema
except ImportError:
    print("python3 jsonschema is not installed; skipping")
    sys.exit(77)


def make_validator(schema_dir, ref):
    docs = {}
    for f in glob.glob(os.path.join(schema_dir, "*.schema.json")) + glob.glob(
            os.path.join(schema_dir, "engines", "*.json")):
        with open(f) as fh:
            s = json.load(fh)
        docs[s["$id"]] = s
    scene = docs["https://tumbler.example/schema/" + ref]
    try:  # jsonschema >= 4.18
        from referencing import Registry, Resource
        reg = Registry().with_resources(
            (k, Resource.from_contents(v)) for k, v in docs.items())
        return jsonschema.Draft202012Validator(scene, registry=reg)
    except ImportError:  # older releases (Debian's 4.10)
        res = jsonschema.RefResolver.from_schema(scene, store=docs)
        return jsonschema.Draft202012Validator(scene, resolver=res)


VALUES = [None, True, False, 0, -1, 1, 0.5, 1.5, 3, 12, 13, 1e9, "", "x", "cw",
          "auto", "circle", "polygon", "regular_polygon", [], [1], [0.1, 0.2],
          [[0, 0], [1, 0], [0, 1]], {}, {"level": 0.3},
          {"mass_fraction": 0.3, "level": 0.2}]


def paths(d, p=()):
    yield p
    if isinstance(d, dict):
        for k, v in d.items():
            yield from paths(v, p + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from paths(v, p + (i,))


def mutate(rng, d):
    d = copy.deepcopy(d)
    for _ in range(rng.randint(1, 3)):
        ps = [p for p in paths(d) if p]
        if not ps:
            break
        p = rng.choice(ps)
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        leaf = parent[p[-1]]
        r = rng.random()
        if r < 0.25 and isinstance(parent, dict):
            del parent[p[-1]]
        elif r < 0.35 and isinstance(parent, dict):
            parent[p[-1] + "x"] = parent.pop(p[-1])
        elif r < 0.45 and isinstance(leaf, (int, float)) and not isinstance(leaf, bool):
            parent[p[-1]] = leaf * rng.choice([-1, 0, 0.5, 2, 100])
        else:
            parent[p[-1]] = copy.deepcopy(rng.choice(VALUES))
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("lines_bin")
    ap.add_argument("schema_dir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--count", type=int, default=2000)
    ap.add_argument("--show", type=int, default=0)
    ap.add_argument("--ref", default=None)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    examples = []
    sub = ("examples", "results") if a.ref else ("examples",)
    for f in sorted(glob.glob(os.path.join(a.schema_dir, *sub, "*.json"))):
        with open(f) as fh:
            examples.append(json.load(fh))
    if not examples:
        print("no examples")
        return 1
    v = make_validator(a.schema_dir, a.ref or "scene.schema.json")
    docs = [rng.choice(examples) if i % 10 == 0 else mutate(rng, rng.choice(examples))
            for i in range(a.count)]
    out = subprocess.run([a.lines_bin] + ([a.ref] if a.ref else []), input="".join(json.dumps(d) + "\n" for d in docs),
                         capture_output=True, text=True, check=True).stdout.splitlines()
    if len(out) != len(docs):
        print(f"expected {len(docs)} verdicts, got {len(out)}")
        return 1
    disagree = valid = shown = 0
    for d, o in zip(docs, out):
        py_ok = v.is_valid(d)
        valid += py_ok
        if py_ok != (o == "OK"):
            disagree += 1
            if disagree <= 10:
                e = next(iter(v.iter_errors(d)), None)
                print(f"DISAGREE: jsonschema {'valid' if py_ok else 'invalid'}, C {o}\n"
                      f"  {json.dumps(d)[:400]}\n"
                      f"  jsonschema: {e and (list(e.absolute_path), e.message[:200])}")
        elif not py_ok and shown < a.show:
            shown += 1
            print("  " + o)
    try:
        from importlib.metadata import version
        ver = version("jsonschema")
    except Exception:
        ver = "?"
    print(f"{len(docs)} documents ({valid} valid): {len(docs) - disagree} agree, "
          f"{disagree} disagree (python-jsonschema {ver})")
    return 1 if disagree else 0


if __name__ == "__main__":
    sys.exit(main())
