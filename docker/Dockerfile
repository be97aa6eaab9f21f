# semap on Debian 12. Vulkan runs on lavapipe (the CPU) by default. On a host with an NVIDIA
# GPU and the NVIDIA container toolkit, run with the GPU (compose.yaml, service semap-nvidia):
# the toolkit mounts the driver's Vulkan ICD into /etc/vulkan/icd.d, and semap prefers a
# discrete GPU over lavapipe by itself.
FROM debian:12
WORKDIR /opt/semap
COPY . /opt/semap
RUN ./scripts/install-deps.sh \
 && ./scripts/build.sh \
 && rm -rf /var/lib/apt/lists/*
EXPOSE 8080
VOLUME /var/lib/semap
ENTRYPOINT ["/opt/semap/build/semap"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8080", "--data", "/var/lib/semap"]
