# The isolate image: the binary on a slim Debian with Mesa's Vulkan drivers (lavapipe renders
# without a GPU; on NVIDIA nodes the container toolkit adds the driver's Vulkan ICD when
# NVIDIA_DRIVER_CAPABILITIES includes graphics). The Kubernetes manifests in
# examples/deploy/k8s name it localhost/isolate:0.1.0:
#
#   podman build -t localhost/isolate:0.1.0 -f Containerfile .      # or docker build
#   podman run --rm localhost/isolate:0.1.0 doctor --adapter software
#
# Stage 1 builds with cargo; stage 2 holds only the binary and its runtime libraries, and
# runs it as an unprivileged user (uid 10001, as the manifests' securityContext says).

FROM docker.io/library/rust:1-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src src
COPY shaders shaders
COPY assets assets
COPY tests tests
COPY examples examples
# The workspace's other member (the Python package): cargo reads its manifest.
COPY python python
RUN cargo build --release --locked --features rerun --bin isolate

FROM docker.io/library/debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      mesa-vulkan-drivers libvulkan1 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --uid 10001 --user-group --create-home --shell /usr/sbin/nologin isolate
COPY --from=build /src/target/release/isolate /usr/local/bin/isolate
USER 10001:10001
WORKDIR /home/isolate
# The Vulkan loader wants a runtime folder.
ENV XDG_RUNTIME_DIR=/tmp
ENTRYPOINT ["isolate"]
CMD ["doctor"]
