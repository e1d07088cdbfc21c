"""``teleop-study export``: a study's tidy CSV files and codebook, from its database."""

from __future__ import annotations

import argparse

from app.cli.common import add_json_option, write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export a study as tidy CSV files with a codebook",
                       description="Write participants.csv, trials.csv, questionnaire.csv, "
                                   "events.csv, samples.csv and codebook.csv of a study into a "
                                   "folder. Participants appear only by their codes (P001); "
                                   "the data of withdrawn participants are left out unless "
                                   "--include-withdrawn.")
    p.add_argument("--db", required=True, metavar="URL",
                   help="database URL, e.g. sqlite:///teleop-study.db or postgresql://...")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the files to")
    p.add_argument("--study", metavar="NAME", help="study name (needed when the database holds "
                                                    "several)")
    p.add_argument("--include-withdrawn", action="store_true",
                   help="also export the data of participants who withdrew (their rows are "
                        "marked: withdrawn = 1)")
    p.add_argument("--zip", metavar="PATH", help="also write the files as one zip archive")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from analysis.export import export_study, zip_folder

    summary = export_study(args.db, args.out, study=args.study,
                           include_withdrawn=args.include_withdrawn,
                           progress=not args.no_progress)
    report = summary.to_dict()
    if args.zip:
        report["zip"] = str(zip_folder(summary.folder, args.zip))
    counts = ", ".join(f"{n} {name}" for name, n in summary.rows.items())
    print(f"exported study {summary.study!r} to {summary.folder}: {counts}"
          + (f"; archive {report['zip']}" if args.zip else ""))
    write_json(args.json, report)
    return 0
