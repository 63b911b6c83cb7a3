# Zero to JupyterHub (Helm chart jupyterhub/jupyterhub, 4.x) for a large class of the
# workbook. On paper: not deployed from this repository; tests/hub/test_deploy.py checks
# that it parses and that it names the image built by hub/Dockerfile.
#
#   helm upgrade --install marine-control jupyterhub/jupyterhub \
#     --namespace marine-control --create-namespace --version 4.2.0 \
#     --values hub/k8s/values.yaml --values secrets.yaml
#
# secrets.yaml (never committed) holds hub.config.GenericOAuthenticator.client_secret.
# Replace every example.org below with the department's names.
#
# The exchange is the same as on one machine (course_lib.grader.exchange): the hub runs
# the exchange service (hub/exchange_service.py) as a managed service inside its pod;
# it alone mounts the exchange volume read-write with inbound/. A student's pod mounts
# only the release (outbound/) and the feedback (feedback/), read-only: there is no
# inbound/ in it to forge, fill or read. Submissions go over HTTP with the student's hub
# token to http://hub:8003, attributed and timed by the service. The service's code comes
# from the release's checkout, at install time:
#
#   --set-file hub.extraFiles.exchange-service.stringData=hub/exchange_service.py \
#   --set-file hub.extraFiles.exchange-core.stringData=course_lib/grader/exchange.py \
#   --set-file hub.extraFiles.exchange-staging.stringData=course_lib/grader/staging.py

hub:
  config:
    JupyterHub:
      authenticator_class: generic-oauth       # the university's single sign-on
    GenericOAuthenticator:
      client_id: marine-control-hub
      oauth_callback_url: https://hub.example.org/hub/oauth_callback
      authorize_url: https://sso.example.org/oauth2/authorize
      token_url: https://sso.example.org/oauth2/token
      userdata_url: https://sso.example.org/oauth2/userinfo
      username_claim: preferred_username
      scope: [openid, profile, groups]
      # the course's groups in the university's directory, as on one machine
      allowed_groups: [course-students, course-instructors]
      auth_state_groups_key: oauth_user.groups
      manage_groups: true
    Authenticator:
      admin_users: []                          # instructors are not hub admins
      enable_auth_state: true
  loadRoles:
    user:
      description: a server of one's own, nothing of anyone else's
      scopes: [self]
  extraConfig:
    00-course: |
      # Instructors (hub group course-instructors) get the Formgrader, the course folder
      # and a larger server; everyone gets a uid of their own so that nbgrader's exchange
      # keeps its file permissions between users (as with system users on one machine).
      def course_hook(spawner):
          groups = {g.name for g in spawner.user.groups}
          spawner.uid = 100000 + spawner.user.id
          spawner.gid = 100
          spawner.fs_gid = 100
          if "course-instructors" in groups:
              spawner.environment["JUPYTER_CONFIG_PATH"] = "/opt/course/venv/etc/jupyter-instructor"
              spawner.mem_limit = "4G"
              spawner.supplemental_gids = [2000]   # course-instructors: reads inbound/
              spawner.volumes = spawner.volumes + [
                  {"name": "course", "persistentVolumeClaim": {"claimName": "marine-control-course"}}]
              # the whole exchange (inbound/ readable through the group, outbound/ and
              # feedback/ writable), instead of the students' two read-only folders
              spawner.volume_mounts = [
                  m for m in spawner.volume_mounts if m.get("name") != "exchange"
              ] + [
                  {"name": "course", "mountPath": "/srv/student/course"},
                  {"name": "exchange", "mountPath": "/srv/nbgrader/exchange"}]
      c.KubeSpawner.pre_spawn_hook = course_hook
    01-exchange: |
      # The exchange service, in the hub's pod (its files from hub.extraFiles below).
      c.JupyterHub.services.append({
          "name": "course-exchange",
          "url": "http://hub:8003",
          "command": ["python3", "/srv/course-exchange/exchange_service.py"],
          "environment": {
              "PYTHONPATH": "/srv/course-exchange",
              "COURSE_ID": "marine-control",
              "NBGRADER_EXCHANGE": "/srv/nbgrader/exchange",
              "COURSE_INSTRUCTORS": "2000",   # the instructors' supplemental gid
              "COURSE_EXCHANGE_PORT": "8003",
              "COURSE_EXCHANGE_IP": "0.0.0.0",
          },
      })
  extraFiles:
    # course_lib/grader/{exchange,staging}.py as the package the service imports
    exchange-service:
      mountPath: /srv/course-exchange/exchange_service.py
    exchange-core:
      mountPath: /srv/course-exchange/course_lib/grader/exchange.py
    exchange-staging:
      mountPath: /srv/course-exchange/course_lib/grader/staging.py
    exchange-init-1:
      mountPath: /srv/course-exchange/course_lib/__init__.py
      stringData: ""
    exchange-init-2:
      mountPath: /srv/course-exchange/course_lib/grader/__init__.py
      stringData: ""
  # The exchange service runs as the hub's user (the chart's uid 1000, not root). It
  # gives each submission to the instructors' group (gid 2000, COURSE_INSTRUCTORS
  # below), which a process may only do for a group it is in: the pod's supplemental
  # group. Collect trusts the folders of the owner of inbound/ (the service), not a
  # student's (course_lib.grader.exchange; tests/hub/test_exchange_core.py runs it so).
  podSecurityContext:
    fsGroup: 1000
    supplementalGroups: [2000]
  extraVolumes:
    - name: exchange
      persistentVolumeClaim:
        claimName: marine-control-exchange
  extraVolumeMounts:
    - name: exchange
      mountPath: /srv/nbgrader/exchange
  service:
    extraPorts:
      - name: exchange
        port: 8003
        targetPort: 8003
  networkPolicy:
    ingress:
      # the students' and instructors' pods reach the exchange service
      - ports: [{port: 8003}]
        from:
          - podSelector:
              matchLabels:
                hub.jupyter.org/network-access-hub: "true"
  db:
    type: sqlite-pvc
    pvc:
      storage: 1Gi

proxy:
  https:
    enabled: true
    hosts: [hub.example.org]
    letsencrypt:
      contactEmail: course-admin@example.org

singleuser:
  image:
    # built by: docker build -f hub/Dockerfile -t <name>:<tag> .  (from the release's tag)
    name: registry.example.org/marine-control/singleuser
    tag: "2027.1"
    pullPolicy: IfNotPresent
  cmd: jupyterhub-singleuser
  defaultUrl: /lab
  uid: 1000
  fsGid: 100
  cpu:
    guarantee: 0.25
    limit: 1
  memory:
    guarantee: 1G
    limit: 2G
  extraEnv:
    OPENBLAS_NUM_THREADS: "1"
    OMP_NUM_THREADS: "1"
    COURSE_ID: marine-control
    NBGRADER_EXCHANGE: /srv/nbgrader/exchange
    COURSE_EXCHANGE_URL: http://hub:8003
    JUPYTER_PREFER_ENV_PATH: "0"
  storage:
    type: dynamic
    capacity: 2Gi
    homeMountPath: /srv/student
    extraVolumes:
      # nbgrader's exchange: one ReadWriteMany volume (NFS, CephFS, Azure Files...) for
      # the whole class, written by the hub's exchange service and the instructors.
      # Students see two of its folders, read-only; instructors get all of it in the
      # course hook (extraConfig 00-course).
      - name: exchange
        persistentVolumeClaim:
          claimName: marine-control-exchange
    extraVolumeMounts:
      - name: exchange
        mountPath: /srv/nbgrader/exchange/marine-control/outbound
        subPath: marine-control/outbound
        readOnly: true
      - name: exchange
        mountPath: /srv/nbgrader/exchange/marine-control/feedback
        subPath: marine-control/feedback
        readOnly: true
  networkPolicy:
    enabled: true
    egressAllowRules:
      privateIPs: false
      nonPrivateIPs: true          # nbgitpuller fetches the workbook from its git host
  lifecycleHooks:
    postStart:
      exec:
        # the students' repository in every home (`python -m tools.hub student-repo`: the
        # release and the course_lib wheel, scanned for solutions; never the workbook's
        # own repository, whose notebooks hold them), kept up to date without
        # overwriting a student's edits
        command: [gitpuller, "https://git.example.org/marine-control/students.git", main, marine-control]

cull:
  enabled: true
  timeout: 3600                    # an idle server stops after an hour; its home stays
  every: 600

scheduling:
  userScheduler:
    enabled: true
  podPriority:
    enabled: true
  userPlaceholder:
    enabled: true
    replicas: 10                   # room for a lecture's first logins
  userPods:
    nodeAffinity:
      matchNodePurpose: prefer

prePuller:
  hook:
    enabled: true
  continuous:
    enabled: true
