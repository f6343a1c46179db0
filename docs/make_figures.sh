#!/usr/bin/env bash
# Makes the README's figures (docs/forward_walk.png, docs/forward_walk_frame.png) with the
# README's own commands, from the repository's root (tests/test_figures.py keeps the two in
# step). Run: bash docs/make_figures.sh   (needs: pip install '.[plot]')
set -euo pipefail
cd "$(dirname "$0")/.."
trap 'rm -f pit.mcap' EXIT
hubowalk simulate plans/forward_walk.yaml -o pit.mcap --bump x=1.27,y=0.1,length=0.4,width=0.18,height=-0.04
hubowalk plot pit.mcap -o docs/forward_walk.png --kind forward --size 10 5.5 --dpi 80
hubowalk render pit.mcap -o docs/forward_walk_frame.png --at 18.25
