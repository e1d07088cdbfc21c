# The study server with PostgreSQL:
#   TELEOP_STUDY_ADMIN_PASSWORD=... POSTGRES_PASSWORD=... docker compose up -d
# Both passwords are required (compose refuses to start without them): there is no default secret.
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_DB: teleop_study
      POSTGRES_USER: teleop
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U teleop -d teleop_study"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  app:
    build: .
    depends_on:
      db:
        condition: service_healthy  # migrations run at the app's start, once the database answers
    environment:
      DATABASE_URL: postgresql://teleop:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@db:5432/teleop_study
      TELEOP_STUDY_ADMIN_PASSWORD: ${TELEOP_STUDY_ADMIN_PASSWORD:?set TELEOP_STUDY_ADMIN_PASSWORD}
      TELEOP_STUDY_PROTOCOL: ${TELEOP_STUDY_PROTOCOL:-default}
      # links and QR codes on the address participants reach (https://... behind the proxy below)
      TELEOP_STUDY_PUBLIC_URL: ${TELEOP_STUDY_PUBLIC_URL:-}
      # X-Forwarded-For is believed from the compose network only (the proxy)
      TELEOP_STUDY_TRUSTED_PROXIES: ${TELEOP_STUDY_TRUSTED_PROXIES:-172.16.0.0/12}
      # the robot model is downloaded once by mujoco_menagerie; an offline lab mounts a copy
      # and sets MENAGERIE_ROOT (see README, "Storage, PostgreSQL and backups")
    ports:
      - "${TELEOP_STUDY_PORT:-8000}:8000"
    volumes:
      - appdata:/var/lib/teleop-study
    # each live session's control loop asks for a real-time (SCHED_FIFO) priority, which a
    # container may only grant with this capability (without it the loops run, less punctually)
    cap_add:
      - SYS_NICE
    ulimits:
      rtprio: 20
    restart: unless-stopped

  # HTTPS in front of the app (browsers give gamepads only to secure contexts): with
  #   TELEOP_STUDY_PUBLIC_HOST=study.lab.example TELEOP_STUDY_PUBLIC_URL=https://study.lab.example \
  #     docker compose --profile https up -d
  # Caddy gets a certificate for the host name (or, for a name only the lab resolves, makes
  # its own: install its root certificate on the participants' machines).
  proxy:
    image: caddy:2
    profiles: ["https"]
    depends_on: [app]
    command: caddy reverse-proxy --from ${TELEOP_STUDY_PUBLIC_HOST:-localhost} --to app:8000
    ports:
      - "443:443"
      - "80:80"
    volumes:
      - caddydata:/data
    restart: unless-stopped

volumes:
  pgdata:
  appdata:
  caddydata:
