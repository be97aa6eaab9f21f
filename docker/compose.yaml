# semap with a persistent data directory.
#   CPU (lavapipe):  docker compose -f docker/compose.yaml up --build semap
#   NVIDIA GPU:      docker compose -f docker/compose.yaml up --build semap-nvidia
services:
  semap:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
    volumes:
      - semap-data:/var/lib/semap
      # Model weights (for example ../shared/models with the ENet files) for uploaded videos;
      # the demo needs none.
      - ${SEMAP_MODELS:-./models}:/opt/models:ro
    environment:
      SEMAP_MODEL_PATH: /opt/models
    restart: unless-stopped
  semap-nvidia:
    extends: semap
    environment:
      SEMAP_MODEL_PATH: /opt/models
      # Vulkan needs the driver's graphics capability, not only compute.
      NVIDIA_DRIVER_CAPABILITIES: compute,graphics,utility
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
volumes:
  semap-data:
