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

volumes:
  pgdata:
  appdata:
