# One image for every process of the stack (compose.yaml; scripts/compose-check.sh builds and
# runs it). Debian 12: PyPI has wheels of every dependency for its Python 3.11 (on Debian 13's
# 3.13 pybullet compiles from source, ~14 min); SWI-Prolog 9.2 is built by scripts/setup.sh.
#
# Two stages: the first has the compilers and builds SWI-Prolog and the virtual environment
# with the dependencies; the second has only what runs them, and the project's source on top:
# a change of the source rebuilds the last two layers only (seconds), never the dependencies.

FROM debian:bookworm-slim AS build
# marked: scripts/compose.sh names this stage syrepoe-build:latest (the cache), none is left nameless
LABEL syrepoe.stage=build
# setup.sh installs the rest (SWI-Prolog's build dependencies). A proxy's CA, if the build
# needs one for PyPI, is mounted at /run/host-ca by the build (scripts/compose.sh): trusted in
# this stage only, it never reaches the final image.
RUN apt-get update && apt-get install -y --no-install-recommends python3 python3-venv ca-certificates \
    && if [ -d /run/host-ca ]; then cp /run/host-ca/*.crt /usr/local/share/ca-certificates/ 2>/dev/null || true; fi \
    && update-ca-certificates
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt PIP_NO_CACHE_DIR=1 SYREPOE_PREFIX=/opt/syrepoe
WORKDIR /app
COPY pyproject.toml constraints.txt ./
COPY scripts/setup.sh scripts/
RUN bash scripts/setup.sh --runtime --deps-only \
    && rm -rf /opt/syrepoe/swipl-*/lib/swipl/doc  # documentation, and its SSL examples' private keys
# pybullet_data is 145 MB of models: the PyBullet world loads the Panda and the plane only
RUN cd "$(.venv/bin/python -c 'import pybullet_data; print(pybullet_data.getDataPath())')" \
    && find . -mindepth 1 -maxdepth 1 ! -name franka_panda ! -name 'plane*' ! -name checker_blue.png \
         ! -name cube.tga ! -name '__init__.py' ! -name __pycache__ -exec rm -rf {} +

FROM debian:bookworm-slim
# What SWI-Prolog, numpy, OpenCV and pybullet link against, and openssl for `syrepoe certs`.
RUN apt-get update && apt-get install -y --no-install-recommends python3 python3-venv ca-certificates openssl \
        libgmp10 libssl3 zlib1g libreadline8 libyaml-0-2 libuuid1 libpcre2-8-0 libarchive13 libedit2 \
        libstdc++6 libgomp1 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --user-group --home-dir /var/lib/syrepoe --create-home --shell /usr/sbin/nologin \
         syrepoe \
    && mkdir -p /recordings && chown syrepoe:syrepoe /recordings
# the processes run as syrepoe (10001): the journals' volume (/var/lib/syrepoe) is its home
COPY --from=build /opt/syrepoe /opt/syrepoe
COPY --from=build /app/.venv /app/.venv
WORKDIR /app
ENV SYREPOE_PREFIX=/opt/syrepoe PATH=/app/.venv/bin:/opt/syrepoe/swipl-9.2.9/bin:$PATH
COPY pyproject.toml constraints.txt README.md ./
COPY scripts/setup.sh scripts/
COPY shared shared
COPY services services
COPY planning planning
COPY syrepoe syrepoe
COPY ontology ontology
COPY examples examples
# the project itself, editable over the dependencies installed above: nothing to download
RUN PIP_NO_INDEX=1 bash scripts/setup.sh --runtime
ENV PYTHONDONTWRITEBYTECODE=1
USER 10001:10001
CMD ["syrepoe", "--help"]
