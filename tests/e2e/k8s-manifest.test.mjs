// `pealab study plan`'s Kubernetes files checked offline (no cluster here): every document parses
// as YAML and validates against the Kubernetes API schema (kubernetes-models: types, required
// fields, enums), and the pieces that make the Job run as written are there: a ReadWriteMany
// claim the Job and the files pod mount, fsGroup for uid 10001, ttlSecondsAfterFinished,
// maxFailedIndexes with backoffLimitPerIndex, and the image tag the README builds.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseAllDocuments } from 'yaml';
import { Job } from 'kubernetes-models/batch/v1/Job';
import { PersistentVolumeClaim } from 'kubernetes-models/v1/PersistentVolumeClaim';
import { Pod } from 'kubernetes-models/v1/Pod';
import { repoRoot } from './harness.mjs';

const KINDS = { Job, PersistentVolumeClaim, Pod };
const bin = process.env.PEALAB_BIN || path.join(repoRoot, 'build', 'pealab');

function plan(shards, extra = []) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pealab-k8s-'));
  execFileSync(bin, ['study', 'plan', path.join(repoRoot, 'server/examples/robustness_study.json'),
    '--shards', String(shards), '--out', dir, ...extra]);
  const docs = {};
  for (const file of ['study-volume.yaml', 'study-job.yaml']) {
    for (const doc of parseAllDocuments(fs.readFileSync(path.join(dir, file), 'utf8'))) {
      assert.deepEqual(doc.errors.map(String), [], `${file}: YAML`);
      const obj = doc.toJS();
      const Kind = KINDS[obj.kind];
      assert.ok(Kind, `${file}: unexpected kind ${obj.kind}`);
      new Kind(obj).validate();  // throws with the path of the first schema violation
      docs[obj.kind] = obj;
    }
  }
  return { dir, ...docs };
}

test('the planned claim, files pod and Indexed Job validate and fit together', () => {
  const { dir, Job: job, PersistentVolumeClaim: pvc, Pod: pod } = plan(12);
  assert.deepEqual(pvc.spec.accessModes, ['ReadWriteMany']);
  const claim = pvc.metadata.name;
  const spec = job.spec;
  assert.equal(spec.completionMode, 'Indexed');
  assert.equal(spec.completions, 12);
  assert.equal(spec.backoffLimitPerIndex, 2);
  assert.ok(spec.maxFailedIndexes >= 1 && spec.maxFailedIndexes < 12, `maxFailedIndexes ${spec.maxFailedIndexes}`);
  assert.ok(spec.ttlSecondsAfterFinished > 0);
  assert.equal(spec.template.spec.restartPolicy, 'Never');  // required by backoffLimitPerIndex
  for (const p of [spec.template.spec, pod.spec]) {
    assert.equal(p.securityContext.fsGroup, 10001);
    assert.equal(p.securityContext.runAsUser, 10001);
    assert.equal(p.volumes[0].persistentVolumeClaim.claimName, claim);
    assert.equal(p.containers[0].volumeMounts[0].name, p.volumes[0].name);
    assert.equal(p.containers[0].volumeMounts[0].mountPath, '/study');
    assert.equal(p.containers[0].image, 'pealab:dev');
  }
  const cmd = spec.template.spec.containers[0].command.join(' ');
  assert.match(cmd, /\/study\/shard-\$JOB_COMPLETION_INDEX\.json/);
  // The tag is what the documented container build makes (README or web/docs).
  const docs = [path.join(repoRoot, 'README.md'), ...fs.readdirSync(path.join(repoRoot, 'web/docs'), { recursive: true })
    .filter((f) => f.endsWith('.md')).map((f) => path.join(repoRoot, 'web/docs', f))];
  assert.ok(docs.some((f) => /buildah bud [^\n]*-t pealab:dev /.test(fs.readFileSync(f, 'utf8'))), 'no documented build of pealab:dev');
  for (let k = 0; k < 12; k++) assert.ok(fs.existsSync(path.join(dir, `shard-${k}.json`)));
});

test('--image and one shard: still valid, maxFailedIndexes at least 1', () => {
  const { Job: job } = plan(1, ['--image', 'registry.example/lab/pealab:0.1.0', '--threads', '4']);
  assert.equal(job.spec.template.spec.containers[0].image, 'registry.example/lab/pealab:0.1.0');
  assert.equal(job.spec.maxFailedIndexes, 1);
  assert.equal(job.spec.template.spec.containers[0].resources.requests.cpu, '4');
});
