# ecoroute service image. Build from the project root:
#   docker build -f docker/Dockerfile -t ecoroute .
# and mount the OSM/DEM data read-only (see ../shared/data/README.md for sources):
#   docker run -p 8000:8000 -v /path/to/data:/data:ro -e ECOROUTE_DATA_DIR=/data ecoroute
# Graphs are built into /app/graph_cache on first start; mount a volume there to keep them.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY app ./app
RUN pip install --no-cache-dir .

EXPOSE 8000
CMD ["ecoroute", "serve", "--host", "0.0.0.0", "--port", "8000", "--region", "andorra"]
