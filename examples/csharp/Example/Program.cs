// A kinescore game client in C# (Mono, .NET, the console twin of the Unity sample): prints a score
// line for every repetition of every session, the same lines as examples/game_client.py, a line when
// a session's state changes, and one per event of a type it knows (newer types are skipped). It runs
// its handlers on the client's receiving thread; a game calls client.Poll() once per frame instead.
//
//     mono kinescore-example.exe --connect tcp/127.0.0.1:7447 [--mode client|peer] [--sessions N]
//         [--start SENSOR/EXERCISE [--set reps=5]... [--session-id ID]] [--profiles]
//
// `--sessions N` exits after N sessions have finished (the test uses it); otherwise Ctrl-C ends it.
// `--start` asks the service for a session (kinescore/control/start) once listening; `--profiles`
// prints the exercises on offer and exits.

using System;
using System.Collections.Generic;
using System.Globalization;
using System.Linq;
using System.Numerics;
using System.Threading;
using Kinescore;

static class Program
{
    static readonly object Output = new object();

    const string UsageText =
        "usage: kinescore-example [--connect ENDPOINT]... [--mode client|peer] [--sessions N]\n"
        + "                         [--start SENSOR/EXERCISE [--set FIELD=VALUE]... [--session-id ID]] [--profiles]";

    static int Main(string[] args)
    {
        var connect = new List<string>();
        string mode = "client", start = null, sessionId = null;
        var set = new Dictionary<string, object>();
        int? sessions = null;
        bool profiles = false;
        for (int i = 0; i < args.Length; i++)
        {
            string flag = args[i];
            if (flag == "-h" || flag == "--help")
            {
                Console.WriteLine(UsageText);
                return 0;
            }
            if (flag == "--profiles")
            {
                profiles = true;
                continue;
            }
            if (i + 1 >= args.Length) return Usage(flag + " needs a value");
            string value = args[++i];
            int n;
            if (flag == "--connect") connect.Add(value);
            else if (flag == "--mode") mode = value;
            else if (flag == "--sessions" && int.TryParse(value, NumberStyles.None, CultureInfo.InvariantCulture, out n)) sessions = n;
            else if (flag == "--start" && value.IndexOf('/') > 0) start = value;
            else if (flag == "--session-id") sessionId = value;
            else if (flag == "--set" && value.IndexOf('=') > 0) set[value.Substring(0, value.IndexOf('='))] = SetValue(value.Substring(value.IndexOf('=') + 1));
            else if (flag == "--sessions" || flag == "--start" || flag == "--set") return Usage(flag + ": cannot read " + value);
            else return Usage("unknown argument " + flag);
        }
        if (connect.Count == 0) connect.Add(KinescoreClient.DefaultEndpoint);

        var lastState = new Dictionary<string, string>();
        int finished = 0;
        var done = new ManualResetEvent(false);
        ZenohSession zenoh;
        try
        {
            zenoh = ZenohSession.Open(ZenohSession.Config(mode, connect));
        }
        catch (ZenohException e)
        {
            Console.Error.WriteLine("kinescore-example: " + e.Message);
            return 1;
        }
        using (zenoh)
        using (var client = new KinescoreClient(zenoh))
        {
            if (profiles)
                return Guarded(() => { foreach (Profile profile in client.Profiles()) Print(profile.Id + "  " + profile.Name); });
            client.RepReceived += rep => Print(RepLine(rep));
            client.StatusReceived += status =>
            {
                lock (lastState)
                {
                    string previous;
                    // Status comes regularly; print it only when the state changes.
                    if (lastState.TryGetValue(status.SessionId, out previous) && previous == status.State) return;
                    lastState[status.SessionId] = status.State;
                    Print(Short(status.SessionId) + "  " + status.State + "  " + status.RepsDone + "/" + status.RepsTarget + " reps");
                    if (status.Finished && sessions.HasValue && ++finished >= sessions.Value) done.Set();
                }
            };
            client.EventReceived += e =>
            {
                // Switch on the kind; an event type newer than this library arrives as Unknown.
                if (e.Kind != EventKind.Unknown) Print(Short(e.SessionId) + "  event " + e.Type);
            };
            client.Listen();
            zenoh.StartReceiving();  // the handlers above run on its thread, one message at a time, in order
            Console.Error.WriteLine("kinescore-example: listening on " + string.Join(", ", connect.ToArray()));
            if (start != null)
            {
                string[] parts = start.Split(new[] { '/' }, 2);
                int code = Guarded(() => Print("started " + client.StartSession(parts[0], parts[1], set, sessionId).SessionId));
                if (code != 0) return code;
            }
            Console.CancelKeyPress += (sender, e) => { e.Cancel = true; done.Set(); };
            // Messages come in the order they arrived, so a session's last rep is printed before its
            // "finished" status ends the wait.
            done.WaitOne();
        }
        return 0;
    }

    /// <summary>Runs a control call: 0, or 1 after printing why the service refused it (or did not answer).</summary>
    static int Guarded(Action call)
    {
        try
        {
            call();
            return 0;
        }
        catch (KinescoreException e)
        {
            Console.Error.WriteLine("kinescore-example: refused: " + e.Code + ": " + e.Message);
            return 1;
        }
    }

    /// <summary>A --set value: a JSON number, true, false or null as such, anything else as text.</summary>
    static object SetValue(string text)
    {
        try
        {
            object value = Json.Parse(text);
            if (!(value is string) && !(value is List<object>) && !(value is IDictionary<string, object>)) return value;
        }
        catch (FormatException)
        {
        }
        return text;
    }

    static int Usage(string problem)
    {
        Console.Error.WriteLine("kinescore-example: " + problem);
        return 2;
    }

    static void Print(string line)
    {
        lock (Output)
        {
            Console.Out.WriteLine(line);
            Console.Out.Flush();
        }
    }

    static string Short(string sessionId)
    {
        return sessionId.Length <= 8 ? sessionId : sessionId.Substring(0, 8);
    }

    /// <summary>One repetition, e.g. `1f3a9c2e  rep  3  both   score  84.2  rom knee_angle_l=88.1 knee_angle_r=91.0`.</summary>
    public static string RepLine(Rep rep)
    {
        string rom = string.Join(" ", rep.Rom.OrderBy(kv => kv.Key, StringComparer.Ordinal)
            .Select(kv => kv.Key + "=" + Fixed(kv.Value, 1)).ToArray());
        string score = rep.Score.HasValue ? Fixed(rep.Score.Value, 1) : "-";
        return Short(rep.SessionId) + "  rep " + rep.Index.ToString(CultureInfo.InvariantCulture).PadLeft(2)
            + "  " + rep.Side.PadRight(5) + "  score " + score.PadLeft(5) + "  rom " + rom + (rep.Partial ? "  partial" : "");
    }

    /// <summary>`value` with `digits` decimals, rounded as Python's format(value, ".1f") rounds: the exact
    /// binary value, half to even. (Mono's "F1" rounds a 15-digit decimal image, so 0.15 would give 0.2.)</summary>
    public static string Fixed(double value, int digits)
    {
        if (double.IsNaN(value)) return "nan";
        if (double.IsInfinity(value)) return value > 0 ? "inf" : "-inf";
        long bits = BitConverter.DoubleToInt64Bits(value);
        int exponent = (int)((bits >> 52) & 0x7FF);
        long mantissa = bits & 0xFFFFFFFFFFFFFL;
        if (exponent == 0) exponent = 1;
        else mantissa |= 1L << 52;
        exponent -= 1075;  // |value| = mantissa * 2^exponent, exactly
        BigInteger scaled = mantissa * BigInteger.Pow(10, digits);
        BigInteger rounded;
        if (exponent >= 0)
        {
            rounded = scaled << exponent;
        }
        else
        {
            BigInteger divisor = BigInteger.One << -exponent;
            BigInteger remainder;
            rounded = BigInteger.DivRem(scaled, divisor, out remainder);
            int half = (remainder * 2).CompareTo(divisor);
            if (half > 0 || (half == 0 && !rounded.IsEven)) rounded += 1;
        }
        string text = rounded.ToString(CultureInfo.InvariantCulture).PadLeft(digits + 1, '0');
        if (digits > 0) text = text.Substring(0, text.Length - digits) + "." + text.Substring(text.Length - digits);
        return bits < 0 ? "-" + text : text;
    }
}
