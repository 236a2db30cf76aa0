# The study server as deployed: the built wheel (migrations, pages and protocols are its package
# data, see setup.py) installed into a clean image, run by an unprivileged user.
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml setup.py README.md ./
COPY app ./app
COPY migrations ./migrations
COPY frontend ./frontend
COPY study_protocols ./study_protocols
RUN pip wheel --no-cache-dir --no-deps --wheel-dir /dist .

# The wheel's dependencies at the versions of requirements.lock (the render extra too, so
# `afs-study render` runs in the image), with the bytecode of the docstring-free interpreter the
# workers run (PYTHONOPTIMIZE=2, see app/api/serve.py) compiled too: the user cannot write it.
FROM python:3.11-slim
COPY --from=build /dist /dist
COPY requirements.lock /tmp/requirements.lock
RUN pip install --no-cache-dir -c /tmp/requirements.lock "$(ls /dist/*.whl)[render]" \
    && python -m compileall -q -o 2 \
       "$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
    && rm -rf /dist /tmp/requirements.lock \
    && useradd --system --uid 10001 --home-dir /data --no-create-home afs \
    && mkdir /data && chown afs:afs /data
# /data holds the SQLite file (when no AFS_DATABASE_URL is given), the admin token and the
# clips; a named volume mounted there starts with this folder's owner, so the user can write.
ENV AFS_DATA_DIR=/data
WORKDIR /data
USER afs
EXPOSE 8000
# A worker loads every study's domain before it answers (up to two minutes on a busy machine);
# /readyz also asks the database.
HEALTHCHECK --interval=10s --timeout=5s --start-period=180s \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=3)"]
CMD ["afs-study", "serve", "--host", "0.0.0.0", "--port", "8000"]
