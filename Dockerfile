# The gearcore dashboard for a class: one container, `panel serve app` on port 5006.
#
#   DOCKER_BUILDKIT=1 docker build -t gearcore .
#   docker run --rm -p 5006:5006 -e GEARCORE_ALLOWED_ORIGINS=myhost:5006 gearcore
#
# docs/deploy.md has the details (settings, read-only root, offline builds, proxies);
# scripts/docker-smoke builds and tests this image on a machine without a registry.
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

# 1 = install wheels from wheels/ only (no package index); 0 = wheels/ first, then the index.
ARG OFFLINE=0
# 1 = Chromium and chromedriver for the PNG export, which renders on the server
# (gearcore.plotting.export.render_png: bokeh's export_png through selenium); 0 = leave them out
# (a smaller image; the export button then says what is missing).
ARG PNG_EXPORT=1

SHELL ["/bin/sh", "-eu", "-c"]

# Debian's packages are not pinned: the base image's release pins them.
# hadolint ignore=DL3008
RUN if [ "$PNG_EXPORT" = 1 ]; then \
        apt-get update; \
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
            chromium chromium-driver fonts-dejavu-core; \
        rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb; \
    fi; \
    groupadd --system --gid 10001 gearcore; \
    useradd --system --uid 10001 --gid gearcore --no-create-home --home-dir /tmp \
        --shell /usr/sbin/nologin gearcore

ENV VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# The package and its dependencies in a virtual environment.  The sources and wheels/
# are mounted, not copied (nothing of them stays in a layer); the build machine's pip
# configuration and CA bundle come in as BuildKit secrets, for this step only, and are
# simply absent when not given.
# Versions are bounded in pyproject.toml, not pinned here (the app extra includes
# selenium, which the PNG export drives).
# hadolint ignore=DL3013
RUN --mount=type=bind,source=.,target=/src,rw \
    --mount=type=secret,id=pip.conf,target=/etc/pip.conf \
    --mount=type=secret,id=pip-xdg.conf,target=/etc/xdg/pip/pip.conf \
    --mount=type=secret,id=pip-constraints.txt,target=/etc/xdg/pip/constraints.txt \
    --mount=type=secret,id=ca-certificates.crt,target=/etc/ssl/certs/ca-certificates.crt \
    if [ "$OFFLINE" = 1 ]; then set -- --no-index; else set --; fi; \
    python3 -m venv "$VIRTUAL_ENV"; \
    pip install --no-cache-dir "$@" --find-links /src/wheels "/src[app]"

# The numba cache, compiled now so that no student waits for it.  At run time it is
# copied to NUMBA_CACHE_DIR (numba needs a writable cache, and the root may be read-only).
# NUMBA_CPU_NAME=generic: the cache stays valid on any x86-64 the image is run on.
ENV NUMBA_CPU_NAME=generic \
    GEARCORE_NUMBA_SEED=/opt/gearcore/numba-cache \
    NUMBA_CACHE_DIR=/tmp/numba-cache
RUN NUMBA_CACHE_DIR="$GEARCORE_NUMBA_SEED" python3 -c \
        "import gearcore; gearcore.simulate(); gearcore.simulate(scenario='full')"; \
    chmod -R a+rX /opt/gearcore

WORKDIR /srv/gearcore
COPY app ./app
COPY scripts/docker-entrypoint /usr/local/bin/gearcore-container
RUN python3 -m compileall -q app

# Settings read by gearcore-container (scripts/docker-entrypoint); see docs/deploy.md.
# BOKEH_RESOURCES=server: BokehJS and Panel's scripts and stylesheets come from this server,
# never a CDN (a classroom may be offline); panel serve's default, stated so that no
# setting of the host's environment changes it.
ENV GEARCORE_ALLOWED_ORIGINS=localhost:5006,127.0.0.1:5006 \
    GEARCORE_PORT=5006 \
    GEARCORE_PREFIX= \
    GEARCORE_USE_XHEADERS=0 \
    GEARCORE_CHECK_UNUSED_SESSIONS_MS=10000 \
    GEARCORE_UNUSED_SESSION_LIFETIME_MS=30000 \
    GEARCORE_WEBSOCKET_MAX_MESSAGE_BYTES=4194304 \
    BOKEH_RESOURCES=server \
    HOME=/tmp

USER 10001:10001
EXPOSE 5006
HEALTHCHECK --interval=30s --timeout=5s --start-period=90s --retries=3 \
    CMD ["gearcore-container", "health"]
ENTRYPOINT ["gearcore-container"]
CMD ["serve"]
