# 1M Gaussians: the bundled udon replicated with centre jitter (benchmark input, not shipped)
import array, random, sys
src, dst, total = sys.argv[1], sys.argv[2], int(sys.argv[3])
data = open(src, 'rb').read()
end = data.index(b'end_header\n') + len(b'end_header\n')
header = data[:end].decode()
n = int(header.split('element vertex ')[1].split()[0])
props = header.count('property float')
body = array.array('f'); body.frombytes(data[end:end + 4 * props * n])
random.seed(1)
out = array.array('f')
copies = (total + n - 1) // n
for c in range(copies):
    chunk = array.array('f', body)
    for r in range(n):
        for d in range(3):
            chunk[r * props + d] += random.gauss(0, 0.005)
    out.extend(chunk)
del out[total * props:]
with open(dst, 'wb') as f:
    f.write(header.replace('element vertex %d' % n, 'element vertex %d' % total).encode())
    f.write(out.tobytes())
