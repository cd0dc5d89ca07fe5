#!/usr/bin/env python3
"""Writes the hostile-input corpus tests/data/hostile/ (deterministic, standard library only).
Every file must be rejected by iss::parse_scene with a SceneError naming the file and a JSON path,
and by `iss solve` with exit code 2 and no output (tests/test_stress.cpp). The very large inputs
(10 MB of whitespace, a million nested arrays) are built at run time by the test instead.

tests/data/hostile/results/ holds hostile result files, made from the committed seed
tests/data/results/case-study-v1-6-edges-newton.json: each must be rejected by
iss::read_result_file with an error naming the file and a JSON path, and by `iss check` with exit
code 2. Files found by the fuzzer (results/fuzz/) are named fuzz-*.json and kept as found."""
import json
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from output_file import write_output_file  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "tests", "data", "hostile")

GOOD = {
    "format": "iss-scene/1",
    "name": "hostile",
    "defaults": {"material": {"E": 8.0e9, "nu": 0.3, "width": 0.15, "thickness": 0.006, "torsion": "thin-strip"},
                 "edges": 21, "twist_start_deg": 0.0, "twist_end_deg": 45.0, "offset": 0.2},
    "strands": [{"id": "1", "start": [-1.95, 0.0, 0.0], "end": [1.95, 0.0, 0.0], "length": 6.0},
                {"id": "2", "start": [-1.0, -1.7320508075688772, 0.0], "end": [1.0, 1.7320508075688772, 0.0],
                 "length": 5.5}],
    "crossings": [{"handle": [0.1, 0.05, 2.0], "order": "1>2"}],
}
GOOD_TEXT = json.dumps(GOOD, indent=1)


def variant(edit):
    d = json.loads(GOOD_TEXT)
    edit(d)
    return json.dumps(d, indent=1)


def setp(path, value):
    def edit(d):
        o = d
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value
    return edit


def main():
    os.makedirs(OUT, exist_ok=True)
    files = {}
    b = lambda s: s.encode("utf-8")
    # Literals JSON does not have.
    files["nan-literal.json"] = b(GOOD_TEXT.replace('"length": 6.0', '"length": NaN'))
    files["infinity-literal.json"] = b(GOOD_TEXT.replace('"E": 8000000000.0', '"E": Infinity'))
    files["minus-infinity-literal.json"] = b(GOOD_TEXT.replace('"twist_end_deg": 45.0', '"twist_end_deg": -Infinity'))
    # Encodings.
    files["utf8-bom-garbage.json"] = b"\xef\xbb\xbf\xef\xbb\xbf" + b(GOOD_TEXT)  # a doubled BOM
    files["utf16.json"] = GOOD_TEXT.encode("utf-16")
    files["invalid-utf8-id.json"] = b(GOOD_TEXT).replace(b'"id": "1"', b'"id": "\xff\xfe"', 1)
    files["nul-in-name.json"] = b(GOOD_TEXT.replace('"name": "hostile"', '"name": "host\\u0000ile"')).replace(
        b'"id": "1"', b'"id": "1\x00"', 1)
    # Truncations and garbage.
    files["truncated-half.json"] = b(GOOD_TEXT[: len(GOOD_TEXT) // 2])
    files["truncated-in-number.json"] = b(GOOD_TEXT[: GOOD_TEXT.index("1.7320508") + 5])
    files["truncated-in-string.json"] = b(GOOD_TEXT[: GOOD_TEXT.index("iss-scene/1") + 4])
    rng = random.Random(20261213)
    files["binary-garbage.json"] = bytes(rng.randrange(256) for _ in range(4096))
    files["trailing-garbage.json"] = b(GOOD_TEXT + "\n}{\x01")
    files["comment.json"] = b(GOOD_TEXT.replace('"name": "hostile",', '"name": "hostile", // a comment'))
    files["empty-file.json"] = b""
    files["only-whitespace.json"] = b(" \n\t\r" * 1000)
    files["top-level-array.json"] = b("[" + GOOD_TEXT + "]")
    files["top-level-string.json"] = b('"iss-scene/1"')
    files["top-level-null.json"] = b("null")
    # Huge and tiny numbers.
    files["span-overflows.json"] = b(variant(lambda d: d["strands"][0].update(
        {"start": [-1e308, 0.0, 0.0], "end": [1e308, 0.0, 0.0], "length": 1.7e308})))
    files["length-1e400.json"] = b(GOOD_TEXT.replace('"length": 6.0', '"length": 1e400'))
    files["length-denormal.json"] = b(variant(lambda d: d["strands"][0].update(
        {"start": [-1e-310, 0.0, 0.0], "end": [1e-310, 0.0, 0.0], "length": 3e-310})))
    files["width-underflow.json"] = b(variant(setp(["defaults", "material", "width"], 1e-320)))
    files["edges-1e300.json"] = b(variant(setp(["defaults", "edges"], 1e300)))
    files["edges-fraction.json"] = b(GOOD_TEXT.replace('"edges": 21', '"edges": 21.000000000000004'))
    files["edges-negative.json"] = b(variant(setp(["defaults", "edges"], -21)))
    files["thousand-digit-number.json"] = b(GOOD_TEXT.replace('"length": 6.0', '"length": 6' + "0" * 1000))
    files["negative-offset.json"] = b(variant(lambda d: d["crossings"][0].update({"offset": -0.2})))
    # Wrong types.
    files["edges-string.json"] = b(variant(setp(["defaults", "edges"], "21")))
    files["start-string.json"] = b(variant(lambda d: d["strands"][0].update({"start": "origin"})))
    files["start-nested.json"] = b(variant(lambda d: d["strands"][0].update({"start": [[-1.95], [0.0], [0.0]]})))
    files["strands-object.json"] = b(variant(setp(["strands"], {"1": GOOD["strands"][0]})))
    files["order-array.json"] = b(variant(lambda d: d["crossings"][0].update({"order": ["1", "2"]})))
    files["material-array.json"] = b(variant(setp(["defaults", "material"], [8e9, 0.3])))
    files["format-number.json"] = b(variant(setp(["format"], 1)))
    files["length-bool.json"] = b(variant(lambda d: d["strands"][0].update({"length": True})))
    files["length-null.json"] = b(variant(lambda d: d["strands"][0].update({"length": None})))
    files["id-number.json"] = b(variant(lambda d: d["strands"][0].update({"id": 1})))
    files["crossing-string.json"] = b(variant(setp(["crossings"], ["1>2"])))
    # Empty things.
    files["empty-object.json"] = b("{}")
    files["empty-start.json"] = b(variant(lambda d: d["strands"][0].update({"start": []})))
    files["empty-order.json"] = b(variant(lambda d: d["crossings"][0].update({"order": ""})))
    files["order-only-separators.json"] = b(variant(lambda d: d["crossings"][0].update({"order": ">>"})))
    files["empty-id.json"] = b(variant(lambda d: d["strands"][0].update({"id": ""})))
    files["empty-key.json"] = b(variant(lambda d: d["strands"][0].update({"": 1})))
    # Structure.
    files["deep-nesting-defaults.json"] = b(GOOD_TEXT.replace('"offset": 0.2', '"offset": ' + "[" * 5000 + "]" * 5000))
    files["deep-nesting-unclosed.json"] = b("{\"format\": \"iss-scene/1\", \"x\": " + "{\"a\":" * 20000)
    files["duplicate-nested-key.json"] = b(GOOD_TEXT.replace('"nu": 0.3', '"nu": 0.3, "nu": 0.25'))
    for name, data in sorted(files.items()):
        write_output_file(os.path.join(OUT, name), data)
    write_hostile_results()


def write_hostile_results():
    out = os.path.join(OUT, "results")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(ROOT, "tests", "data", "results", "case-study-v1-6-edges-newton.json"), "rb") as f:
        good = json.loads(f.read().decode("utf-8"))
    for st in good["stages"]:  # the reader skips the histories: small files, the same paths
        st["history"] = []
    text = json.dumps(good)

    def edit(change):
        d = json.loads(text)
        change(d)
        return json.dumps(d).encode("utf-8")

    def overlap(key, value):
        return edit(lambda d: d["stages"][2]["overlaps"][0].update({key: value}))

    files = {
        # A double cast to int beyond its range is undefined behaviour: vertex indices must be integers.
        "top-vertex-1e300.json": overlap("top_vertex", 1e300),
        "top-vertex-nan-null.json": overlap("top_vertex", None),
        "top-vertex-negative.json": overlap("bottom_vertex", -1),
        "top-vertex-fraction.json": overlap("top_vertex", 2.5),
        "top-vertex-2-to-the-64.json": text.encode("utf-8").replace(
            b'"top_vertex": %d' % good["stages"][2]["overlaps"][0]["top_vertex"], b'"top_vertex": 18446744073709551615', 1),
        # nlohmann throws out_of_range, not parse_error, for a number beyond a double.
        "number-1e400.json": text.replace('"offset": 0.2', '"offset": 1e400', 1).encode("utf-8"),
        "vertices-one-short.json": edit(lambda d: d["stages"][0]["strands"][0]["vertices"].pop()),
        "directors-one.json": edit(lambda d: d["stages"][0]["strands"][0].update(
            {"vertices": d["stages"][0]["strands"][0]["vertices"][:2],
             "directors": d["stages"][0]["strands"][0]["directors"][:1]})),
        "vertex-two-numbers.json": edit(lambda d: d["stages"][1]["strands"][1]["vertices"][3].pop()),
        "vertex-string.json": edit(lambda d: d["stages"][1]["strands"][1]["vertices"].__setitem__(3, "x")),
        "stages-object.json": edit(lambda d: d.update({"stages": {"elastica": d["stages"][0]}})),
        "stage-unknown.json": edit(lambda d: d["stages"][1].update({"stage": "relaxed"})),
        "status-number.json": edit(lambda d: d["stages"][0].update({"status": 0})),
        "strand-null.json": edit(lambda d: d["stages"][0]["strands"].__setitem__(0, None)),
        "bending-stiffness-three.json": edit(lambda d: d["stages"][0]["strands"][0].update(
            {"bending_stiffness": [1.0, 2.0, 3.0]})),
        "format-wrong.json": edit(lambda d: d.update({"format": "iss-result/2"})),
        "format-missing.json": edit(lambda d: d.pop("format")),
        "overlap-form-unknown.json": edit(lambda d: d["formulation"].update({"overlap": "tangent"})),
        "nan-literal.json": text.replace('"kkt_residual": ', '"kkt_residual": NaN, "x": ', 1).encode("utf-8"),
        "truncated-half.json": text[: len(text) // 2].encode("utf-8"),
        "empty-file.json": b"",
        "top-level-array.json": b"[" + text.encode("utf-8") + b"]",
        "deep-nesting.json": b'{"format": "iss-result/1", "scene": ' + b"[" * 20000 + b"]" * 20000 + b"}",
    }
    for name, data in sorted(files.items()):
        write_output_file(os.path.join(out, name), data)


if __name__ == "__main__":
    main()
