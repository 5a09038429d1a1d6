# Image for the web and worker services of docker-compose.yml.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 ffmpeg \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY requirements.txt .
RUN pip install --no-cache-dir -r requirements.txt
COPY . .
ENV DJANGO_SETTINGS_MODULE=config.settings APP_VAR_DIR=/srv/var
# numba's compiled loops (fusion/tracking) are cached here, so a worker compiles them once, not at
# every start (the application folder is read-only for the app user in many deployments).
ENV NUMBA_CACHE_DIR=/srv/var/numba-cache
