# One image for the API and the workers (the command picks the role):
#   docker build -f docker/Dockerfile -t thermoplan .        (from the repository root)
#   docker run thermoplan serve --host 0.0.0.0 --port 8000
#   docker run thermoplan worker
# Builds from a clean checkout: the viewer's script (git-ignored) is bundled in a node stage.

# The 3-D viewer's script: three.js bundled by esbuild, both pinned by viewer/package-lock.json.
FROM node:20-bookworm-slim AS viewer
# The ISA-95 Job Control NodeSet2 that `thermoplan opcua` imports (the OPC Foundation's, MIT),
# from npm's node-opcua-nodesets pinned by nodeset/package-lock.json, as `make nodeset` does.
WORKDIR /src/nodeset
COPY nodeset/package.json nodeset/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error \
    && test -s node_modules/node-opcua-nodesets/nodesets/opc.ua.isa95-jobcontrol.nodeset2.xml
WORKDIR /src/viewer
COPY viewer/package.json viewer/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY viewer/build.mjs ./
COPY viewer/src ./src
# Writes /src/service/web/viewer/static/viewer.js (the path the Python package serves it from).
RUN node build.mjs && test -s /src/service/web/viewer/static/viewer.js

FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# libgl1/libglib2.0-0: matplotlib and trimesh's optional imports; libgomp1: OpenMP in the
# numerical wheels (embree, ompl, pinocchio); curl: the health check. Not pinned: the
# bookworm point releases carry security fixes, and the base image pins the distribution.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libgomp1 curl \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# Dependencies first (cached while only the sources change): install the project's
# metadata with empty packages, then the real sources without touching dependencies.
# docker/requirements.lock pins every dependency (with hashes) of ".[postgres,dask]".
COPY docker/requirements.lock ./
RUN pip install --require-hashes -r requirements.lock
COPY pyproject.toml README.md ./
COPY api_schemas ./api_schemas
COPY planning ./planning
COPY thermal ./thermal
COPY service ./service
COPY --from=viewer /src/service/web/viewer/static/viewer.js ./service/web/viewer/static/viewer.js
# the NodeSet (its licence in its header) and the npm package's licence; `thermoplan opcua` reads it
# through THERMOPLAN_OPCUA_NODESET (its default path is that of a checkout)
COPY --from=viewer /src/nodeset/node_modules/node-opcua-nodesets/nodesets/opc.ua.isa95-jobcontrol.nodeset2.xml \
     /src/nodeset/node_modules/node-opcua-nodesets/LICENSE ./nodeset/
ENV THERMOPLAN_OPCUA_NODESET=/app/nodeset/opc.ua.isa95-jobcontrol.nodeset2.xml
RUN pip install --no-deps . \
    && python -P -c "import service.web.app, service.jobs.worker, service.web.viewer.router as v; assert v.BUNDLE.is_file()" \
    && test -s "$THERMOPLAN_OPCUA_NODESET"

# Unprivileged user; uploads, artifacts (and the SQLite file when no DATABASE_URL) in /data,
# which api and workers must share (a volume).
RUN useradd --create-home --uid 10001 thermoplan && mkdir -p /data && chown thermoplan /data
USER 10001
ENV THERMOPLAN_DATA_DIR=/data
VOLUME ["/data"]
# 8000: the API; 49152/udp: KUKA RSI (THERMOPLAN_RSI_BIND) for execute jobs on a worker.
EXPOSE 8000 49152/udp

# Ready, not only alive: the store answers and its migrations are applied.
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["curl", "-fsS", "http://127.0.0.1:8000/readyz"]

ENTRYPOINT ["thermoplan"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8000"]
