// Decodes the stream's Draco chunks off the main thread (a classic worker, so that it can load
// three's Draco wasm wrapper with importScripts from the viewer's own origin). Attributes are
// found by name (attribute metadata), as the server writes them: POSITION, COLOR, and the
// GENERIC "label" and "confidence".
/// <reference lib="webworker" />

interface DracoModule {
  [key: string]: any; // eslint-disable-line @typescript-eslint/no-explicit-any
}
declare function importScripts(...urls: string[]): void;
declare function DracoDecoderModule(config: { wasmBinary: ArrayBuffer }): Promise<DracoModule>;

const scope = self as unknown as DedicatedWorkerGlobalScope;
let loaded: Promise<DracoModule> | null = null;

function draco(): Promise<DracoModule> {
  if (!loaded) {
    // Relative to this script: assets/ in the build, src/ in development; draco/ is beside.
    importScripts(new URL('../draco/draco_wasm_wrapper.js', scope.location.href).href);
    loaded = fetch(new URL('../draco/draco_decoder.wasm', scope.location.href).href)
      .then((r) => {
        if (!r.ok) throw new Error(`draco_decoder.wasm: HTTP ${r.status}`);
        return r.arrayBuffer();
      })
      .then((wasmBinary) => DracoDecoderModule({ wasmBinary }));
  }
  return loaded;
}

function attributeData(
  m: DracoModule,
  decoder: DracoModule,
  cloud: DracoModule,
  attribute: DracoModule,
  type: 'f32' | 'u8',
): Float32Array | Uint8Array {
  const n = cloud.num_points() * attribute.num_components();
  const bytes = n * (type === 'f32' ? 4 : 1);
  const ptr = m._malloc(bytes);
  try {
    decoder.GetAttributeDataArrayForAllPoints(cloud, attribute, type === 'f32' ? m.DT_FLOAT32 : m.DT_UINT8, bytes, ptr);
    const heap = (m.HEAPU8 as Uint8Array).buffer;
    return type === 'f32' ? new Float32Array(heap, ptr, n).slice() : new Uint8Array(heap, ptr, n).slice();
  } finally {
    m._free(ptr);
  }
}

async function decode(bytes: Uint8Array) {
  const m = await draco();
  const decoder = new m.Decoder();
  const cloud = new m.PointCloud();
  try {
    const array = new Int8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    const status = decoder.DecodeArrayToPointCloud(array, array.byteLength, cloud);
    if (!status.ok()) throw new Error(`draco: ${status.error_msg()}`);
    const named = (name: string) => {
      const id = decoder.GetAttributeIdByMetadataEntry(cloud, 'name', name);
      if (id < 0) throw new Error(`draco: no attribute named ${name}`);
      return decoder.GetAttribute(cloud, id);
    };
    const positionId = decoder.GetAttributeId(cloud, m.POSITION);
    const colorId = decoder.GetAttributeId(cloud, m.COLOR);
    if (positionId < 0 || colorId < 0) throw new Error('draco: no POSITION or COLOR');
    return {
      positions: attributeData(m, decoder, cloud, decoder.GetAttribute(cloud, positionId), 'f32') as Float32Array,
      rgb: attributeData(m, decoder, cloud, decoder.GetAttribute(cloud, colorId), 'u8') as Uint8Array,
      label: attributeData(m, decoder, cloud, named('label'), 'u8') as Uint8Array,
      confidence: attributeData(m, decoder, cloud, named('confidence'), 'u8') as Uint8Array,
      dynamic: attributeData(m, decoder, cloud, named('dynamic'), 'u8') as Uint8Array,
    };
  } finally {
    m.destroy(cloud);
    m.destroy(decoder);
  }
}

scope.onmessage = async (event: MessageEvent<{ id: number; bytes: Uint8Array }>) => {
  const { id, bytes } = event.data;
  try {
    const c = await decode(bytes);
    scope.postMessage({ id, chunk: c }, [c.positions.buffer, c.rgb.buffer, c.label.buffer, c.confidence.buffer, c.dynamic.buffer]);
  } catch (error) {
    scope.postMessage({ id, error: error instanceof Error ? error.message : String(error) });
  }
};
