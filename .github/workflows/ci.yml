name: ci
on: [push, pull_request]
jobs:
  test:
    runs-on: ubuntu-latest
    env:
      # Tests read the real samples and reference fixtures from the shared folder that sits beside
      # the checkout (`../shared`); point GRASP_SHARED elsewhere if your runner keeps it elsewhere.
      GRASP_SHARED: ${{ github.workspace }}/../shared
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: actions/cache@v4
        with:
          path: ~/.cache/grasp-rs
          key: libtorch-2.11.0
      - run: bash .ci/run
