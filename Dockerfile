# The uav-aco web app in a container, for a classroom server.
#
#   docker build -t uav-aco .
#   docker run --rm -p 8080:8080 uav-aco                      # the classic 20x20 map
#   docker run --rm -p 8080:8080 uav-aco uav-aco serve project_30x30_blocks --host 0.0.0.0
#
# Then open http://<this machine>:8080. Inside the container the app binds
# 0.0.0.0 (so that the published port reaches it) and says so with a warning:
# anyone who can reach the port can see and edit the map.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/var/cache/uav-aco/numba

RUN useradd --create-home --uid 10001 uav

WORKDIR /src
# Only what the package needs (pyproject names README.md as its readme).
COPY pyproject.toml README.md ./
COPY planner ./planner
COPY app ./app
COPY static_maps ./static_maps

# Install the package (not editable), then compile the numba kernels into the
# on-disk cache once at build time so the first Run does not wait for them.
# The warm-up runs outside /src so that it compiles the installed modules
# (numba's cache is keyed on the source file's path).
RUN pip install . \
    && mkdir -p "$NUMBA_CACHE_DIR" \
    && cd / && rm -rf /src \
    && python -m planner.warmup \
    && chown -R uav:uav /var/cache/uav-aco

WORKDIR /home/uav
USER uav

# 8081: the presenter's port. Inside the container it must listen on 0.0.0.0 to be published at all;
# publish it on the host's loopback only: docker run -p 8080:8080 -p 127.0.0.1:8081:8081 uav-aco
EXPOSE 8080 8081
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8080/', timeout=4)" || exit 1

CMD ["uav-aco", "serve", "--host", "0.0.0.0", "--port", "8080", "--presenter-host", "0.0.0.0", "--presenter-port", "8081"]
