# A GitHub Actions workflow that fails the build when isolation results regress: it renders
# headless on Mesa lavapipe (no GPU), runs every planner on the paper's ten configurations,
# and compares the result with a baseline committed to the repository.
#
# Make the baseline once, on the same kind of runner, and commit it:
#   isolate run --json > ci/baseline.json
# Refresh it (and commit) whenever a change is meant to move the figures.
name: isolation regression gate

on: [push, pull_request]

jobs:
  gate:
    runs-on: ubuntu-24.04
    steps:
      - uses: actions/checkout@v4
      - name: Software Vulkan driver (lavapipe)
        run: |
          sudo apt-get update
          sudo apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1
      - uses: dtolnay/rust-toolchain@stable
      - name: Build
        run: cargo build --release --locked
      - name: Adapter
        run: ./target/release/isolate doctor --adapter software
      - name: Run
        run: ./target/release/isolate run --json --adapter software > current.json
      - name: Gate against the baseline
        # Exit 1 (a failed step) when a planner's metric is worse than the baseline's by more
        # than its tolerance; the table of deltas is in the log either way.
        run: |
          ./target/release/isolate compare ci/baseline.json current.json \
            --tolerance success_pct=1 --tolerance failure_pct=1
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: isolation-results
          path: current.json
