# teleop-study: the study server. Build with `docker compose build` (see docker-compose.yml).
FROM python:3.11-slim-bookworm

# MuJoCo renders nothing here, but its wheel links OpenGL and X libraries
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libegl1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /srv/teleop-study
# the CPU build of PyTorch first, so that the project's range never pulls a CUDA build
RUN pip install --no-cache-dir --index-url https://download.pytorch.org/whl/cpu "torch==2.13.0"
COPY pyproject.toml README.md ./
COPY models models
COPY study_protocol study_protocol
COPY analysis analysis
COPY app app
COPY bench bench
COPY frontend frontend
COPY maps maps
RUN pip install --no-cache-dir -e .

# the server's own files (exports, demonstrations); the database lives in PostgreSQL
ENV TELEOP_STUDY_HOST=0.0.0.0 TELEOP_STUDY_PORT=8000 TELEOP_STUDY_DATA_DIR=/var/lib/teleop-study \
    TELEOP_STUDY_MAP_ROOT=/srv/teleop-study
RUN useradd --system --create-home teleop && mkdir -p /var/lib/teleop-study \
    && chown teleop /var/lib/teleop-study
USER teleop
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --retries=6 \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health')"
CMD ["teleop-study", "serve"]
