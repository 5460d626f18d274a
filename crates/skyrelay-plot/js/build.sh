#!/usr/bin/env bash
# Rebuilds ../assets/three-bundle.min.js from the pinned npm packages
# (package-lock.json) and copies three.js's licence beside it.
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund
version="$(node -p 'JSON.parse(require("fs").readFileSync("node_modules/three/package.json")).version')"
npx esbuild entry.js --bundle --format=iife --global-name=SKY3 --minify --legal-comments=none \
  --target=es2020 --banner:js="/* three.js $version (MIT licence, three-LICENSE.txt), bundled by js/build.sh */" \
  --outfile=../assets/three-bundle.min.js
cp node_modules/three/LICENSE ../assets/three-LICENSE.txt
echo "three $version -> ../assets/three-bundle.min.js ($(wc -c < ../assets/three-bundle.min.js) bytes)"
