// The pieces the map view draws with: the point material (world-sized round points, hidden
// classes and moving points dropped in the shader), line materials for the trajectory and the
// camera, and the offscreen image a still view refines before it shows it. Every material
// writes its colour as given (sRGB bytes), so that an image drawn offscreen and copied to the
// canvas looks exactly like one drawn on the canvas.
import * as THREE from 'three';

// Classes the shader can hide; class sets have at most 64 classes (the CRF's limit).
export const MAX_CLASSES = 64;

const pointVertexShader = /* glsl */ `
  attribute float cls;
  attribute float dynamic;
  uniform float size;
  uniform float showDynamic;
  uniform float scale;
  uniform float hidden[${MAX_CLASSES}];
  varying vec3 vColor;
  void main() {
    vColor = color;
    vec4 mv = modelViewMatrix * vec4(position, 1.0);
    gl_Position = projectionMatrix * mv;
    // Points keep their size in the world (metres), with a floor of one pixel.
    gl_PointSize = max(1.0, size * scale / max(-mv.z, 1e-3));
    int c = int(cls + 0.5);
    if ((c < ${MAX_CLASSES} && hidden[c] > 0.5) || (dynamic > 0.5 && showDynamic < 0.5))
      gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
  }`;

const pointFragmentShader = /* glsl */ `
  varying vec3 vColor;
  void main() {
    vec2 d = gl_PointCoord - vec2(0.5);
    if (dot(d, d) > 0.25) discard;  // round points
    gl_FragColor = vec4(vColor, 1.0);
  }`;

/** The material of every chunk; its uniforms are the view's point size, scale and filters. */
export function pointMaterial(): THREE.ShaderMaterial {
  return new THREE.ShaderMaterial({
    vertexShader: pointVertexShader,
    fragmentShader: pointFragmentShader,
    vertexColors: true,
    uniforms: {
      size: { value: 0.01 },
      scale: { value: 500 },
      hidden: { value: new Array<number>(MAX_CLASSES).fill(0) },
      showDynamic: { value: 1 },
    },
  });
}

/** A line material of one colour, 0xRRGGBB as shown. */
export function lineMaterial(rgb: number): THREE.ShaderMaterial {
  const colour = new THREE.Vector3((rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255).divideScalar(255);
  return new THREE.ShaderMaterial({
    vertexShader: 'void main() { gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); }',
    fragmentShader: 'uniform vec3 colour; void main() { gl_FragColor = vec4(colour, 1.0); }',
    uniforms: { colour: { value: colour } },
  });
}

/** A camera pyramid in the camera's frame (z forward), 0.15 units deep. */
export function makeFrustum(): THREE.LineSegments {
  const d = 0.15, w = 0.1, h = 0.075;
  const o = [0, 0, 0];
  const c = [[-w, -h, d], [w, -h, d], [w, h, d], [-w, h, d]];
  const v: number[] = [];
  for (const k of c) v.push(...o, ...k);
  for (let i = 0; i < 4; ++i) v.push(...c[i], ...c[(i + 1) % 4]);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
  return new THREE.LineSegments(g, lineMaterial(0x4fc3f7));
}

/**
 * An image drawn offscreen (colour and depth) and copied to the canvas when asked. Drawing a
 * still view's slices here instead of on the canvas spares the page a canvas update per slice,
 * which costs as much as the slice itself with a software renderer.
 */
export class OffscreenImage {
  readonly target = new THREE.WebGLRenderTarget(1, 1, { depthBuffer: true });
  private readonly quad: THREE.Mesh;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);

  constructor() {
    const material = new THREE.ShaderMaterial({
      vertexShader: 'varying vec2 vUv; void main() { vUv = uv; gl_Position = vec4(position.xy, 0.0, 1.0); }',
      fragmentShader: 'uniform sampler2D image; varying vec2 vUv; void main() { gl_FragColor = texture2D(image, vUv); }',
      uniforms: { image: { value: this.target.texture } },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), material);
    this.quad.frustumCulled = false;
    this.scene.add(this.quad);
  }

  /** Matches the canvas's drawing buffer. */
  resize(renderer: THREE.WebGLRenderer): void {
    const size = renderer.getDrawingBufferSize(new THREE.Vector2());
    this.target.setSize(size.x, size.y);
  }

  /** Compiles the copy's shaders now, not when a refining view first shows its image. */
  compile(renderer: THREE.WebGLRenderer): void {
    renderer.compile(this.scene, this.camera);
  }

  /** Copies the image to the canvas. */
  present(renderer: THREE.WebGLRenderer): void {
    renderer.setRenderTarget(null);
    renderer.autoClear = false;
    renderer.render(this.scene, this.camera);
  }
}
