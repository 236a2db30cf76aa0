# Two app hosts on one PostgreSQL behind a proxy (Caddy, deploy/Caddyfile), on one machine for
# a try-out: `docker compose -f docker-compose.two-hosts.yml up`, then http://localhost:8000.
# On two machines each runs one `app` (see the README, "Deploying on two machines"); the
# database, `migrate` and the proxy run once. Rate limits and console sessions are counted in
# the database, so they hold across the hosts; a participant may be sent to either host at
# any step.
x-app: &app
  build: .
  env_file: .env
  environment:
    AFS_DATABASE_URL: postgresql+psycopg://afs:${POSTGRES_PASSWORD:?set it in .env}@db:5432/afs_study
    AFS_TRUSTED_PROXIES: 172.16.0.0/12  # the proxy's network: the client's address is believed
    AFS_LOG_FORMAT: json
  volumes:
    - app-data:/data

x-app-host: &app-host
  <<: *app
  depends_on:
    migrate:
      condition: service_completed_successfully
    render:
      condition: service_completed_successfully
  healthcheck:
    test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=3)"]
    interval: 10s
    timeout: 5s
    start_period: 180s
    retries: 3
  restart: unless-stopped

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

  app1:
    <<: *app-host
  app2:
    <<: *app-host

  proxy:
    image: caddy:2
    depends_on: [app1, app2]
    ports:
      - "8000:8000"
    volumes:
      - ./deploy/Caddyfile:/etc/caddy/Caddyfile:ro
    restart: unless-stopped

volumes:
  db-data:
  app-data:
