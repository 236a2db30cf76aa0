FROM python:3.11-slim
WORKDIR /srv/afs-study
COPY pyproject.toml README.md alembic.ini ./
COPY app ./app
COPY migrations ./migrations
COPY study_protocols ./study_protocols
COPY frontend ./frontend
RUN pip install --no-cache-dir .
ENV AFS_DATA_DIR=/data
EXPOSE 8000
CMD ["afs-study", "serve", "--host", "0.0.0.0", "--port", "8000"]
