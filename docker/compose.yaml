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
    restart: unless-stopped
  semap-nvidia:
    extends: semap
    environment:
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
