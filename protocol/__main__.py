"""``python -m protocol``: regenerate or check SPEC.md's tables, the test vectors and the
firmware's generated C protocol code."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocol import cgen, specgen, vectors
from protocol.hashing import canonical_schema, schema_hash


def _vectors(args: argparse.Namespace) -> int:
    if args.write:
        args.file.write_text(vectors.render(), encoding="utf-8")
        print(f"wrote {args.file}")
        return 0
    count, problems = vectors.check_file(args.file)
    for p in problems:
        print(f"MISMATCH {p}", file=sys.stderr)
    print(f"{count} vectors, {len(problems)} mismatches")
    return 1 if problems else 0


def _stale() -> list[str]:
    stale = []
    if vectors.VECTORS_PATH.read_text(encoding="utf-8") != vectors.render():
        stale.append(f"{vectors.VECTORS_PATH.name} is stale: run `make generate`")
    text = specgen.SPEC_PATH.read_text(encoding="utf-8")
    if specgen.render(text) != text:
        stale.append(f"{specgen.SPEC_PATH.name} tables are stale: run `make generate`")
    stale += cgen.stale()
    return stale


def _spec(args: argparse.Namespace) -> int:
    text = specgen.SPEC_PATH.read_text(encoding="utf-8")
    new = specgen.render(text)
    if args.write:
        specgen.SPEC_PATH.write_text(new, encoding="utf-8")
        print(f"wrote {specgen.SPEC_PATH}")
        return 0
    if new != text:
        print("SPEC.md tables are stale: run `make generate`", file=sys.stderr)
        return 1
    print("SPEC.md tables match the message table")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m protocol", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("vectors", help="check (default) or rewrite protocol/vectors.json")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true", help="check every vector (the default)")
    g.add_argument("--write", action="store_true", help="regenerate the file")
    p.add_argument("--file", type=Path, default=vectors.VECTORS_PATH,
                   help="vectors file to check (default: protocol/vectors.json)")
    p.set_defaults(func=_vectors)
    p = sub.add_parser("spec", help="check (default) or rewrite SPEC.md's generated tables")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true", help="fail if the tables are stale")
    g.add_argument("--write", action="store_true", help="rewrite the tables")
    p.set_defaults(func=_spec)
    p = sub.add_parser("generate", help="rewrite SPEC.md's tables, vectors.json and the C code")
    p.set_defaults(func=lambda a: _generate())
    p = sub.add_parser("check", help="check the vectors and that nothing generated is stale")
    p.set_defaults(func=lambda a: _check())
    p = sub.add_parser("fuzz", help="fuzz the decoder and report inputs, crashes, peak memory")
    p.add_argument("--runs", type=int, default=100_000, help="inputs to try (default 100000)")
    p.add_argument("--engine", choices=("random", "atheris"), default="random",
                   help="random: seeded mutation fuzzer; atheris: coverage-guided libFuzzer")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--crash-dir", type=Path, default=None, help="save crashing inputs here")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=lambda a: _fuzz(a))
    p = sub.add_parser("cfuzz", help="fuzz the firmware's C decoder (UBSan, ASan) and cross-check "
                       "it against the Python decoder (build it first: make firmware)")
    p.add_argument("--runs", type=int, default=1_000_000,
                   help="inputs per harness, generated in C (default 1000000)")
    p.add_argument("--cross-check", type=int, default=100_000, metavar="N",
                   help="inputs also compared with StreamDecoder's outcomes (default 100000)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--crash-dir", type=Path, default=None,
                   help="save crashing inputs here (default firmware/fuzz/regressions)")
    p.add_argument("--json", action="store_true", help="print each report as a JSON object")
    p.set_defaults(func=lambda a: _cfuzz(a))
    p = sub.add_parser("hash", help="print the schema hash and the canonical schema")
    p.set_defaults(func=lambda a: print(f"0x{schema_hash():08X}\n{canonical_schema()}", end="")
                   or 0)
    args = parser.parse_args(argv)
    return int(args.func(args))


def _fuzz(args: argparse.Namespace) -> int:
    from protocol import fuzz

    return fuzz.main(args.runs, args.engine, args.seed, args.crash_dir, args.json)


def _cfuzz(args: argparse.Namespace) -> int:
    from protocol import cfuzz

    if args.runs < 0 or args.cross_check < 0 or args.seed < 0:
        print("python -m protocol cfuzz: --runs, --cross-check and --seed must be >= 0",
              file=sys.stderr)
        return 2
    return cfuzz.main(args.runs, args.cross_check, args.seed, args.crash_dir, args.json)


def _generate() -> int:
    rc = _spec(argparse.Namespace(write=True))
    # vectors.json first: the C vector data is generated from it
    rc = rc or _vectors(argparse.Namespace(write=True, file=vectors.VECTORS_PATH))
    if rc:
        return rc
    for path in cgen.write_all():
        print(f"wrote {path}")
    return 0


def _check() -> int:
    rc = _vectors(argparse.Namespace(write=False, file=vectors.VECTORS_PATH))
    for s in _stale():
        print(s, file=sys.stderr)
        rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
