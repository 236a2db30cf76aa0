# The study server with PostgreSQL on one machine. Copy .env.example to .env and set its
# password and admin token, then `docker compose up`, and open http://localhost:8000.
#
# Order of start: the database; then `migrate` (the schema, once) and `render` (every robot clip
# of the shipped study, into the app-data volume; it finishes at once when they are there
# already); then the app, which a proxy or orchestrator may send traffic to once /readyz says
# 200. Two app hosts on one database behind a proxy: docker-compose.two-hosts.yml.
x-app: &app
  build: .
  env_file: .env
  environment:
    AFS_DATABASE_URL: postgresql+psycopg://afs:${POSTGRES_PASSWORD:?set it in .env}@db:5432/afs_study
  volumes:
    - app-data:/data  # owned by the image's user: a new named volume copies /data's owner

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: afs
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set it in .env}
      POSTGRES_DB: afs_study
    volumes:
      - db-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U afs -d afs_study"]
      interval: 2s
      timeout: 3s
      retries: 30
    restart: unless-stopped

  migrate:
    <<: *app
    command: ["afs-study", "migrate"]
    depends_on:
      db:
        condition: service_healthy
    restart: "no"

  render:
    <<: *app
    command: ["afs-study", "render", "--protocol", "kinova_delivery", "--jobs", "2",
              "--no-progress"]
    restart: "no"

  app:
    <<: *app
    depends_on:
      migrate:
        condition: service_completed_successfully
      render:
        condition: service_completed_successfully
    ports:
      - "8000:8000"
    # A worker loads every study's domain before it answers (up to two minutes on a busy
    # machine), so the health check's start period is longer than that; readiness includes
    # the database.
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=3)"]
      interval: 10s
      timeout: 5s
      start_period: 180s
      retries: 3
    restart: unless-stopped

volumes:
  db-data:
  app-data:
