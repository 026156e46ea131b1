// Unity sample of the com.kinescore.client package: add it to a GameObject, set the endpoint of a
// running `kinescore serve --listen tcp/0.0.0.0:7447`, and wire the UnityEvents in the Inspector (or
// subscribe to the C# events from a script). It subscribes on Start and closes on OnDestroy.
//
// Zenoh never calls into C# from its own threads: the native library queues what arrives, and Update
// takes it out once per frame (client.Poll()), so every handler below runs on Unity's main thread, one
// message at a time in arrival order, and may touch the scene. Nothing here blocks the main thread:
// the control query runs in Task.Run and its answer comes back on the main thread.
//
// Not compiled in this repository's CI (it needs UnityEngine); its kinescore calls are those of the
// console example (examples/csharp/Example), which is.

using System;
using System.Threading.Tasks;
using Kinescore;
using UnityEngine;
using UnityEngine.Events;

public sealed class KinescoreListener : MonoBehaviour
{
    [Serializable] public sealed class RepEvent : UnityEvent<int, float, bool> { }  // index, score (NaN: none), partial
    [Serializable] public sealed class StatusEvent : UnityEvent<string, int, int> { }  // state, reps done, reps target

    [Tooltip("Zenoh endpoint of kinescore serve (its --listen) or of a Zenoh router")]
    public string endpoint = KinescoreClient.DefaultEndpoint;
    [Tooltip("A session id, or * for every session")]
    public string sessionId = "*";
    [Tooltip("Also receive the per-frame results (joint angles for an avatar, up to 30 a second)")]
    public bool frames;

    public RepEvent onRep = new RepEvent();
    public StatusEvent onStatus = new StatusEvent();

    public event Action<Rep> RepReceived;
    public event Action<Status> StatusReceived;
    public event Action<SessionEvent> EventReceived;
    public event Action<FrameResult> FrameReceived;
    public event Action<Summary> SummaryReceived;

    KinescoreClient client;

    void Start()
    {
        try
        {
            client = KinescoreClient.Connect(endpoint, "client");  // events raised by Poll, in Update
        }
        catch (ZenohException e)
        {
            Debug.LogError("kinescore: cannot connect to " + endpoint + ": " + e.Message);
            enabled = false;
            return;
        }
        client.RepReceived += rep =>
        {
            onRep.Invoke(rep.Index, rep.Score.HasValue ? (float)rep.Score.Value : float.NaN, rep.Partial);
            if (RepReceived != null) RepReceived(rep);
        };
        client.StatusReceived += status =>
        {
            onStatus.Invoke(status.State, status.RepsDone, status.RepsTarget);
            if (StatusReceived != null) StatusReceived(status);
        };
        client.EventReceived += e =>
        {
            switch (e.Kind)
            {
                case EventKind.TrackingLost:
                    Debug.Log("kinescore: tracking lost at " + e.T);
                    break;
                case EventKind.Unknown:
                    break;  // a type newer than this package: skip it (e.Type names it)
            }
            if (EventReceived != null) EventReceived(e);
        };
        client.FrameReceived += frame => { if (FrameReceived != null) FrameReceived(frame); };
        client.SummaryReceived += summary => { if (SummaryReceived != null) SummaryReceived(summary); };
        client.MessageFailed += (key, error) => Debug.LogWarning("kinescore: " + key + ": " + error.Message);
        client.Zenoh.HandlerFailed += Debug.LogException;
        client.Listen(sessionId, frames);
    }

    void Update()
    {
        if (client != null) client.Poll();
    }

    /// <summary>Asks the service to start a session; `started` runs on the main thread with its id,
    /// or with null after the refusal was logged.</summary>
    public void StartExercise(string sensorId, string exercise, Action<string> started)
    {
        KinescoreClient connected = client;
        if (connected == null) throw new InvalidOperationException("not connected");
        Task.Run(() => connected.StartSession(sensorId, exercise)).ContinueWith(task =>
        {
            if (task.IsFaulted)
            {
                Debug.LogWarning("kinescore: start refused: " + task.Exception.GetBaseException().Message);
                started(null);
            }
            else
            {
                started(task.Result.SessionId);
            }
        }, TaskScheduler.FromCurrentSynchronizationContext());  // Unity's main-thread context
    }

    void OnDestroy()
    {
        if (client == null) return;
        client.Dispose();  // undeclares the subscribers and closes the Zenoh session
        client = null;
    }
}
