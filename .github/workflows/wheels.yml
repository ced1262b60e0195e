# Wheels for every platform, each tested by the pytest suite on the wheel it built, an sdist
# that builds, and a PyPI release on a version tag (trusted publishing: no token is stored).
# Separate from .ci/run (the lint and test job, under 30 minutes). Checked locally by
# check-jsonschema (GitHub's workflow schema) and zizmor in .ci/run's lint step; its Linux job's
# commands are tools/test_wheel.sh after `maturin build`, which run here as they do there.
#
# Actions are pinned to commits (their release tags in the comments): a publishing workflow runs
# no code that a moved tag could change.
#
# One wheel per platform: the extension is built for CPython's stable ABI (pyo3 abi3-py310), so
# it loads into every CPython >= 3.10. Free-threaded CPython (3.13t, 3.14t) has no stable ABI:
# there, pip builds the sdist (Rust needed).
name: wheels

on:
  push:
    tags: ["v*"]
  pull_request:
    paths:
      - "Cargo.toml"
      - "Cargo.lock"
      - "pyproject.toml"
      - ".github/workflows/wheels.yml"
      - "tools/test_wheel.sh"
  workflow_dispatch:

permissions: {}

concurrency:
  group: wheels-${{ github.ref }}
  cancel-in-progress: true

env:
  # The tests are tested on this Python, not the 3.10 the wheel is built for: abi3 in action.
  TEST_PYTHON: "3.12"

jobs:
  wheel:
    name: ${{ matrix.name }}
    runs-on: ${{ matrix.runner }}
    permissions:
      contents: read
    strategy:
      fail-fast: false
      matrix:
        include:
          - { name: manylinux x86_64, runner: ubuntu-24.04, target: x86_64, manylinux: "2_28" }
          - { name: manylinux aarch64, runner: ubuntu-24.04-arm, target: aarch64, manylinux: "2_28" }
          - { name: musllinux x86_64, runner: ubuntu-24.04, target: x86_64-unknown-linux-musl, manylinux: musllinux_1_2, musl: true }
          - { name: musllinux aarch64, runner: ubuntu-24.04-arm, target: aarch64-unknown-linux-musl, manylinux: musllinux_1_2, musl: true }
          - { name: macOS x86_64, runner: macos-13, target: x86_64 }
          - { name: macOS arm64, runner: macos-14, target: aarch64 }
          - { name: Windows x86_64, runner: windows-latest, target: x64 }
    steps:
      - uses: actions/checkout@3d3c42e5aac5ba805825da76410c181273ba90b1 # v7.0.1
        with:
          persist-credentials: false
      - uses: actions/setup-python@5fda3b95a4ea91299a34e894583c3862153e4b97 # v7.0.0
        with:
          python-version: "3.10"
      - name: Build the wheel (dist profile, abi3)
        # On x86-64 Linux build.rs adds the x86-64-v3 build of the extension (loaded on CPUs
        # that have it); every wheel runs on any CPU of its architecture.
        uses: PyO3/maturin-action@e83996d129638aa358a18fbd1dfb82f0b0fb5d3b # v1.51.0
        with:
          target: ${{ matrix.target }}
          manylinux: ${{ matrix.manylinux || 'off' }}
          args: --profile dist --out dist
      - uses: actions/upload-artifact@bbbca2ddaa5d8feaa63e36b76fdaad77386f024f # v7.0.0
        with:
          name: wheel-${{ matrix.runner }}-${{ matrix.target }}
          path: dist/*.whl
      - uses: actions/setup-python@5fda3b95a4ea91299a34e894583c3862153e4b97 # v7.0.0
        if: ${{ !matrix.musl }}
        with:
          python-version: ${{ env.TEST_PYTHON }}
      - name: pytest on the wheel
        if: ${{ !matrix.musl }}
        shell: bash
        run: PYTHON=python tools/test_wheel.sh dist
      - name: pytest on the wheel's baseline build (the runner's CPU loads the x86-64-v3 one)
        if: ${{ matrix.target == 'x86_64' && runner.os == 'Linux' }}
        run: HARPY_RS_CPU=x86-64 PYTHON=python tools/test_wheel.sh dist
      - name: pytest on the wheel (Alpine)
        if: ${{ matrix.musl }}
        run: |
          docker run --rm -v "$PWD":/io -w /io python:3.12-alpine sh -c '
            apk add --no-cache bash tar ffmpeg &&
            IMAGEIO_FFMPEG_EXE=/usr/bin/ffmpeg PYTHON=python3 bash tools/test_wheel.sh dist
          '

  sdist:
    runs-on: ubuntu-24.04
    permissions:
      contents: read
    steps:
      - uses: actions/checkout@3d3c42e5aac5ba805825da76410c181273ba90b1 # v7.0.1
        with:
          persist-credentials: false
      - uses: actions/setup-python@5fda3b95a4ea91299a34e894583c3862153e4b97 # v7.0.0
        with:
          python-version: ${{ env.TEST_PYTHON }}
      - name: Build the sdist
        uses: PyO3/maturin-action@e83996d129638aa358a18fbd1dfb82f0b0fb5d3b # v1.51.0
        with:
          command: sdist
          args: --out dist
      - name: Install it from source and walk
        run: |
          python -m venv /tmp/sdist-venv
          /tmp/sdist-venv/bin/python -m pip install dist/*.tar.gz
          cd /tmp && /tmp/sdist-venv/bin/harpy-rs walk --duration 2 --out /tmp/sdist-walk
      - uses: actions/upload-artifact@bbbca2ddaa5d8feaa63e36b76fdaad77386f024f # v7.0.0
        with:
          name: sdist
          path: dist/*.tar.gz

  publish:
    # Trusted publishing: PyPI trusts this workflow of this repository (configured once on
    # PyPI); the job gets a short-lived token through OIDC.
    if: ${{ startsWith(github.ref, 'refs/tags/v') }}
    needs: [wheel, sdist]
    runs-on: ubuntu-24.04
    environment:
      name: pypi
      url: https://pypi.org/p/harpy-rs
    permissions:
      id-token: write
    steps:
      - uses: actions/download-artifact@3e5f45b2cfb9172054b4087a40e8e0b5a5461e7c # v8.0.1
        with:
          path: dist
          merge-multiple: true
      - uses: pypa/gh-action-pypi-publish@81e9d935c883d0b210363ab89cf05f3894778450 # v1.8.14
        with:
          packages-dir: dist
