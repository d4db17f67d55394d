# One image for every process of the stack (compose.yaml). Debian 13: its SWI-Prolog
# (9.2.9) is new enough for janus; scripts/setup.sh installs the rest.
FROM debian:trixie-slim
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3 python3-venv python3-dev gcc ca-certificates swi-prolog-nox \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY . /app
RUN bash scripts/setup.sh
ENV PATH=/app/.venv/bin:$PATH
CMD ["syrepoe", "--help"]
